#!/usr/bin/env bash
# On the device: builds the CUDA twin's variants (sm_90, nvcc), times each over the dumped
# tables in DATA (./sw_NAME DATA RUNS [lpt|blk]), then profiles the base `largest` kernel with
# Nsight Compute (stall reasons by SASS line). Results under $OUT.
cd "$(dirname "$0")"
data=$1
O=${OUT:-/tmp/out}; mkdir -p $O
nvidia-smi --query-gpu=name,driver_version,clocks.sm --format=csv > $O/smi.txt 2>&1
build() { local n=$1; shift; nvcc -O3 -arch=sm_90 -lineinfo "$@" -Xptxas -v -o /tmp/sw_$n sweep.cu > $O/build_$n.txt 2>&1 || echo "BUILD FAIL $n" >> $O/fail.txt; }
build e1 -DESTIMATOR=1u & build e0 -DESTIMATOR=0u & build e1_mb16 -DESTIMATOR=1u -DMINBLOCKS=16 &
build e1_c16 -DESTIMATOR=1u -DSTACK_CAP=16 & build e1_sh16 -DESTIMATOR=1u -DSTACK_CAP=16 -DSHARED_STACK=1 &
build e1_ch2 -DESTIMATOR=1u -DCHAINS=2 &
wait
cat $O/fail.txt 2>/dev/null; grep -h "registers" $O/build_*.txt
t() { echo -n "$1 "; /tmp/sw_$2 $data 5 $3 | tee -a $O/times.txt; }
t base_e1 e1; t lpt_e1 e1 lpt; t blk_e1 e1 blk; t base_e0 e0; t blk_e0 e0 blk
t mb16_e1 e1_mb16; t c16_e1 e1_c16; t sh16_e1 e1_sh16; t ch2_e1 e1_ch2; t base_e1b e1
timeout 120 ncu --clock-control none --set full --import-source yes -k sweep -c 1 -o /tmp/rep_e1 /tmp/sw_e1 $data 1 > $O/ncu_e1.log 2>&1
ncu -i /tmp/rep_e1.ncu-rep --page details --csv > $O/details_e1.csv 2>&1
ncu -i /tmp/rep_e1.ncu-rep --page source --csv --print-source sass > $O/src_sass_e1.csv 2>&1
gzip -f $O/src_*.csv
