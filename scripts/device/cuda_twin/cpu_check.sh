#!/usr/bin/env bash
# Builds the CUDA twin for the CPU (g++, shim/cuda_runtime.h) and runs it once over the dumped
# tables in DIR: its mean AO must equal the lscli run's. Extra arguments go to g++ (-D...).
set -euo pipefail
cd "$(dirname "$0")"
dir=$1; shift
# `LEAN=1` builds lean.cu instead (its extra arguments likewise).
src=$([ -n "${LEAN:-}" ] && echo lean.cu || echo sweep.cu)
g++ -O2 -std=c++17 -DTWIN_ON_CPU -Ishim -x c++ "$src" -o /tmp/cuda_twin_cpu "$@"
/tmp/cuda_twin_cpu "$dir" 1
