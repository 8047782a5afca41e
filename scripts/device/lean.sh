#!/usr/bin/env bash
# Device side (one call; run from the repository root as `bash .device/lean.sh` after staging
# `.device/lscli.gz`, `.device/variants.py` and `.device/pipeline-stats.gz` with stage.sh and
# copying this file there): the line-hull WGSL variants of the AO kernel against the base, then
# variants of the lean prototype (scripts/device/cuda_twin/lean.cu), each over the tables of
# the same call's lscli run. Results in $OUT/lean.tgz.
for f in .gl/*.deb; do dpkg -x $f /; done; ldconfig
export PATH=/usr/local/cuda/bin:$PATH LINESWEEP_ADAPTER=nvidia
W=/tmp/tw; mkdir -p $W/tab $W/tabi
gunzip -c .device/lscli.gz > /tmp/lscli; chmod +x /tmp/lscli
nvidia-smi --query-gpu=name,driver_version,clocks.sm --format=csv | tee $W/smi.txt
LS_DUMP_TABLES=$W/tab /tmp/lscli ao --scene 1920x1080 -q --json --out /tmp/o.npy --estimator largest > $W/l.json
LS_DUMP_TABLES=$W/tabi /tmp/lscli ao --scene 1920x1080 -q --json --out /tmp/o.npy > $W/i.json
grep -h -E '"gpu_ms"|mean_obs' $W/l.json $W/i.json
cp $W/tab/user_*.bin $W/tab/depth.bin; cp $W/tabi/user_*.bin $W/tabi/depth.bin
S="--scene 1920x1080 -q --json"
/tmp/lscli ao $S --out /tmp/o.npy --estimator largest > /dev/null; LS_DUMP_WGSL=$W/kl.wgsl /tmp/lscli ao $S --out /tmp/o.npy --estimator largest > /dev/null
mkdir -p $W/var; python3 .device/variants.py $W/kl.wgsl $W/var linehull linehull_peeled linehull_free nopush
V() { n=$1; shift; env "$@" /tmp/lscli ao $S --out /tmp/o_$n.npy --estimator largest > $W/v_$n.json 2>$W/v_$n.err; python3 -c "import json,sys; r=json.load(open(sys.argv[1])); print(sys.argv[2], '%.3f'%r['gpu_ms'], '%.6f'%r['mean_obscurance'])" $W/v_$n.json $n | tee -a $W/vk.txt; }
for r in 1 2 3; do V base X=1; V linehull_peeled LS_WGSL_OVERRIDE=$W/var/linehull_peeled.wgsl; V linehull_free LS_WGSL_OVERRIDE=$W/var/linehull_free.wgsl; done
V nopush LS_WGSL_OVERRIDE=$W/var/nopush.wgsl
gunzip -c .device/pipeline-stats.gz > /tmp/pstats; chmod +x /tmp/pstats; cp $W/kl.wgsl $W/var/base.wgsl
timeout 60 /tmp/pstats $W/var/base.wgsl $W/var/linehull_peeled.wgsl $W/var/linehull_free.wgsl 2>&1 | grep -i -E "sweep|regist|wgsl" | cut -c1-300 | tee $W/pstats.txt
python3 -c "
import numpy as np
a=np.load('/tmp/o_base.npy')
for n in ['linehull_peeled','linehull_free']:
    b=np.load('/tmp/o_%s.npy'%n); d=np.abs(a-b); print(n,'rmse vs base %.5f max %.4f'%(np.sqrt(np.nanmean(d**2)),np.nanmax(d)))
" 2>&1 | tee -a $W/vk.txt
cd scripts/device/cuda_twin
B() { n=$1; f=$2; shift 2; nvcc -O3 -arch=sm_90 -lineinfo -Xptxas -v "$@" -o /tmp/x_$n $f > $W/b_$n.txt 2>&1; }
B h1f lean.cu -DESTIMATOR=1u -DHYBRID=1 -use_fast_math & B hb1 lean.cu -DESTIMATOR=1u -DHYBRID=1 -DBLOCKS=1 -use_fast_math &
B np lean.cu -DESTIMATOR=1u -DHYBRID=1 -DNOPUSH -use_fast_math & B l1f lean.cu -DESTIMATOR=1u -use_fast_math &
B npl lean.cu -DESTIMATOR=1u -DNOPUSH -use_fast_math &
wait; grep -H registers $W/b_*.txt | sed 's/ptxas info *://'
T() { echo -n "$1 "; /tmp/x_$1 $W/$2 7 blk | tee -a $W/times.txt; }
for r in 1 2; do T h1f tab; T hb1 tab; T np tab; T l1f tab; T npl tab; done
rm -rf $W/tab/*.bin $W/tabi/*.bin
tar czf $OUT/lean.tgz -C $W .
