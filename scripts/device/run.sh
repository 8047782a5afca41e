#!/usr/bin/env bash
# Device-side driver: phases given as arguments. Results go to $W/res.tsv and logs; all of
# $W is tarred into $W/all.tgz at the end (the device returns at most 8 files).
cd "$(dirname "$0")/.."
W=/tmp/w; mkdir -p $W
[ -n "$SMOKE" ] || { for f in .gl/*.deb; do dpkg -x $f /; done; ldconfig; }
export LINESWEEP_ADAPTER=${LINESWEEP_ADAPTER:-nvidia}
mkdir -p /tmp/b $W/r
for f in .device/*.gz; do n=$(basename $f .gz); gunzip -c $f > /tmp/b/$n; chmod +x /tmp/b/$n; done
[ -n "$SMOKE" ] || nvidia-smi --query-gpu=name,driver_version,clocks.sm,clocks.max.sm,utilization.gpu --format=csv | tee $W/smi0.txt
[ -n "$SMOKE" ] || nvidia-smi --query-gpu=timestamp,clocks.sm,utilization.gpu,temperature.gpu,power.draw --format=csv -lms 100 > $W/smi.log 2>&1 &
[ -n "$SMOKE" ] || nvidia-smi -q -d PERFORMANCE,CLOCK,POWER > $W/smiq.txt 2>&1
L=${L:-/tmp/b/lscli}
S=${S:-"--scene 1920x1080 -q --json --out /tmp/o.npy"}
summ() { python3 -c '
import json,sys
name=sys.argv[1]; r=json.load(open(sys.argv[2]))
b=r["run"]["batches"]
f=r.get("frames") or {}
steady=["frames %.3f min %.3f first %.3f diff %.1e" % (f["median_ms"], f["min_ms"], f["frames_ms"][0], f["max_diff_vs_run"])] if f else []
print("\t".join([name, "%.3f"%r["gpu_ms"], "%.3f"%sum(x["sweep_ms"] for x in b), str(r["run"]["finish_ms"]), "%.6f"%r["mean_obscurance"], str(r["run"]["segment_steps"]), str(sum(x["threads"] for x in b))] + steady))' "$@"; }
one() { # name env... -- args...
  local name=$1; shift; local envs=(); while [ "$1" != "--" ]; do envs+=("$1"); shift; done; shift
  if env "${envs[@]}" $L ao $S "$@" > $W/r/$name.json 2> $W/r/$name.err; then summ $name $W/r/$name.json | tee -a $W/res.tsv
  else echo "$name FAILED $(tail -c 300 $W/r/$name.err)" | tee -a $W/res.tsv; fi
}
tables() { # DIR args...: the tables of a 1080p run with these args dumped into DIR as cuda_twin reads them (the depth as depth.bin)
  local dir=$1; shift; mkdir -p $dir
  LS_DUMP_TABLES=$dir $L ao --scene 1920x1080 -q --json --out /tmp/o.npy "$@" > $dir.json; cp $dir/user_*.bin $dir/depth.bin
}
cuda() { # NAME SOURCE FLAGS...: cuda_twin/SOURCE built with the device's nvcc (fast math) as /tmp/x_NAME, its log in $W/b_NAME.txt
  local name=$1 src=$2; shift 2
  (cd scripts/device/cuda_twin && PATH=/usr/local/cuda/bin:$PATH nvcc -O3 -arch=sm_90 -use_fast_math "$@" -o /tmp/x_$name $src > $W/b_$name.txt 2>&1)
}
cuda_run() { # LABEL NAME DIR: /tmp/x_NAME over the tables in DIR, seven runs, longest first by block, its JSON line into res.tsv
  echo -n "$1 " | tee -a $W/res.tsv; /tmp/x_$2 $3 7 blk 2>&1 | tee -a $W/res.tsv
}
for phase in "$@"; do case $phase in
quick)
  one base1 LS_DUMP_WGSL=$W/k1080.wgsl -- ; one base2 X=1 -- ; one base3 X=1 --
  one largest1 X=1 -- --estimator largest; one largest2 X=1 -- --estimator largest
  mkdir -p /tmp/var; python3 .device/variants.py $W/k1080.wgsl /tmp/var > /dev/null
  (timeout 60 /tmp/b/pipeline-stats /tmp/var/*.wgsl; NO_LOOP_BOUND=1 timeout 20 /tmp/b/pipeline-stats /tmp/var/base.wgsl) > $W/pstats.txt 2>&1; cut -c1-400 $W/pstats.txt | head -40
  for v in base nopush nopush_nostore nopush_nostore_nofetch nowalk nostore nofetch noslope; do
    one ov_${v}_1 LS_WGSL_OVERRIDE=/tmp/var/$v.wgsl -- ; one ov_${v}_2 LS_WGSL_OVERRIDE=/tmp/var/$v.wgsl -- ; done
  for c in 2 8 32; do one cap$c LS_WGSL_OVERRIDE=/tmp/var/cap$c.wgsl -- ; done
  one count LS_WGSL_OVERRIDE=/tmp/var/count.wgsl --
  one ov_ahead2_1 LS_WGSL_OVERRIDE=/tmp/var/ahead2.wgsl -- ; one ov_ahead2_2 LS_WGSL_OVERRIDE=/tmp/var/ahead2.wgsl --
  for g in 32 128 256; do one wg${g}_1 LS_WG=$g LS_WGSL_OVERRIDE=/tmp/var/wg$g.wgsl -- ; one wg${g}_2 LS_WG=$g LS_WGSL_OVERRIDE=/tmp/var/wg$g.wgsl -- ; done
  for t in loops all; do one trusted_${t}_1 LS_TRUSTED=$t -- ; one trusted_${t}_2 LS_TRUSTED=$t -- ; done
  for s in 128 256 1024; do one seg$s X=1 -- --segment $s; done
  for d in 4 8 32; do one dirs$d X=1 -- --directions $d; done
  one base4 X=1 -- ;;
smoke)
  one base1 LS_DUMP_WGSL=$W/k1080.wgsl -- ; mkdir -p /tmp/var; python3 .device/variants.py $W/k1080.wgsl /tmp/var > /dev/null; one ov_nopush LS_WGSL_OVERRIDE=/tmp/var/nopush.wgsl -- ; one trusted LS_TRUSTED=all -- ;;
core)
  (which ncu nsys nvdisasm cuobjdump; ls -d /usr/local/cuda* /opt/nvidia* 2>/dev/null) > $W/tools.txt 2>&1; cat $W/tools.txt
  one base1 LS_DUMP_WGSL=$W/k1080.wgsl -- ; mkdir -p /tmp/var; python3 .device/variants.py $W/k1080.wgsl /tmp/var > /dev/null
  (timeout 60 /tmp/b/pipeline-stats /tmp/var/base.wgsl /tmp/var/nopush.wgsl /tmp/var/cap8.wgsl /tmp/var/vecwalk2.wgsl /tmp/var/private_stack.wgsl /tmp/var/vecwalk2_private.wgsl; NO_LOOP_BOUND=1 timeout 20 /tmp/b/pipeline-stats /tmp/var/base.wgsl) > $W/pstats.txt 2>&1; cut -c1-600 $W/pstats.txt | grep sweep
  for v in nopush nodigest nodigest_nofetch nopush_nostore_nofetch nowalk ahead2 noslope vecwalk vecwalk2 raystart private_stack vecwalk2_private; do one ov_$v LS_WGSL_OVERRIDE=/tmp/var/$v.wgsl -- ; done
  one wg128 LS_WG=128 LS_WGSL_OVERRIDE=/tmp/var/wg128.wgsl -- ; one wg32 LS_WG=32 LS_WGSL_OVERRIDE=/tmp/var/wg32.wgsl --
  one trusted_all LS_TRUSTED=all -- ; one trusted_loops LS_TRUSTED=loops -- ; one vecwalk_trusted LS_TRUSTED=all LS_WGSL_OVERRIDE=/tmp/var/vecwalk.wgsl -- ; one count LS_WGSL_OVERRIDE=/tmp/var/count.wgsl -- ; one seg256 X=1 -- --segment 256 ;;
last) # the shortest informative call: the driver's statistics and the leading candidates
  one base1 LS_DUMP_WGSL=$W/k1080.wgsl -- ; mkdir -p /tmp/var; python3 .device/variants.py $W/k1080.wgsl /tmp/var > /dev/null
  (timeout 30 /tmp/b/pipeline-stats /tmp/var/base.wgsl /tmp/var/private_stack.wgsl /tmp/var/vecwalk2.wgsl /tmp/var/raystart.wgsl) > $W/pstats.txt 2>&1; cut -c1-600 $W/pstats.txt | grep sweep
  for v in raystart private_stack vecwalk2 nodigest; do one ov_$v LS_WGSL_OVERRIDE=/tmp/var/$v.wgsl -- ; done
  one trusted_all LS_TRUSTED=all -- ; one base2 X=1 -- ; L=/tmp/b/lscli_raystart one raystart_bin X=1 -- ; one ov_raystart2 LS_WGSL_OVERRIDE=/tmp/var/raystart.wgsl -- ; one base3 X=1 -- ;;
probe) # the driver's statistics, where the time goes, and the cheap candidates
  one base1 LS_DUMP_WGSL=$W/k1080.wgsl -- ; mkdir -p /tmp/var; python3 .device/variants.py $W/k1080.wgsl /tmp/var > /dev/null
  (timeout 40 /tmp/b/pipeline-stats /tmp/var/base.wgsl /tmp/var/nopush.wgsl /tmp/var/cap8.wgsl /tmp/var/private_stack.wgsl /tmp/var/vecwalk.wgsl /tmp/var/noinitcopy.wgsl /tmp/var/wgstack32.wgsl; NO_LOOP_BOUND=1 timeout 20 /tmp/b/pipeline-stats /tmp/var/base.wgsl) > $W/pstats.txt 2>&1; cut -c1-700 $W/pstats.txt | grep -v '^$' | head -30
  for v in nowarm nopush nodigest cap8 cap32 cap64 noinitcopy noinitcopy_private wgstack32 wgstack32_noinitcopy vecwalk private_stack count; do one ov_$v LS_WGSL_OVERRIDE=/tmp/var/$v.wgsl -- ; done
  one ov_wgstack64_wg32 LS_WG=32 LS_WGSL_OVERRIDE=/tmp/var/wgstack64_wg32.wgsl -- ; one ov_wgstack32_2 LS_WGSL_OVERRIDE=/tmp/var/wgstack32.wgsl --
  one trusted_loops LS_TRUSTED=loops -- ; one trusted_all LS_TRUSTED=all -- ; one base2 X=1 --
  for s in 256 512 1024; do one seg$s X=1 -- --segment $s; done
  one largest X=1 -- --estimator largest; one largest_trusted LS_TRUSTED=all -- --estimator largest; one base3 X=1 -- ;;
mini)
  one base1 LS_DUMP_WGSL=$W/k1080.wgsl -- ; mkdir -p /tmp/var; python3 .device/variants.py $W/k1080.wgsl /tmp/var > /dev/null
  (timeout 30 /tmp/b/pipeline-stats /tmp/var/base.wgsl /tmp/var/nopush.wgsl) > $W/pstats.txt 2>&1; cut -c1-600 $W/pstats.txt | grep sweep
  one ov_nopush LS_WGSL_OVERRIDE=/tmp/var/nopush.wgsl -- ; one trusted_all LS_TRUSTED=all -- ;;
unroll) # lscli_unroll (axis loops written out by the generator) against lscli, with its driver statistics
  L=/tmp/b/lscli_unroll one unroll_base LS_DUMP_WGSL=$W/k_unroll.wgsl -- ; (timeout 30 /tmp/b/pipeline-stats $W/k_unroll.wgsl) > $W/pstats_unroll.txt 2>&1; cut -c1-700 $W/pstats_unroll.txt | grep -v '^$' | head -12
  for i in 1 2 3; do one base_u$i X=1 -- ; L=/tmp/b/lscli_unroll one unroll_int_$i X=1 -- ; one base_lar_u$i X=1 -- --estimator largest; L=/tmp/b/lscli_unroll one unroll_lar_$i X=1 -- --estimator largest; done
  L=/tmp/b/lscli_unroll one unroll_trusted LS_TRUSTED=loops -- ;;
peel) # the walk's and the push's first two visits side by side (variants peel, peel_push, push_peel)
  one peel_base LS_DUMP_WGSL=$W/k1080.wgsl -- ; mkdir -p /tmp/var; python3 .device/variants.py $W/k1080.wgsl /tmp/var > /dev/null
  (timeout 30 /tmp/b/pipeline-stats /tmp/var/base.wgsl /tmp/var/peel_push.wgsl /tmp/var/norec.wgsl) > $W/pstats_peel.txt 2>&1; cut -c1-700 $W/pstats_peel.txt | grep -v '^$' | head -12
  for i in 1 2; do for v in base peel peel_push push_peel peel_all norec; do one ov_${v}_p$i LS_WGSL_OVERRIDE=/tmp/var/$v.wgsl -- ; done; done
  for v in nodigest_nofetch nowarm; do one ov_${v}_p LS_WGSL_OVERRIDE=/tmp/var/$v.wgsl -- ; done
  one ov_peel_all_trusted LS_TRUSTED=loops LS_WGSL_OVERRIDE=/tmp/var/peel_all.wgsl -- ; one trusted_loops_p LS_TRUSTED=loops -- ;;
cand) # the candidates staged on 2026-12-24: select_visit (a WGSL variant) against the base kernel, and .device/lscli_s2 (second_heights_recomputed.patch) against lscli, both estimators, 1080p and 1024x436 at 16 directions, three rounds alternating; then the driver's statistics (registers) of each kernel
  for sz in 1920x1080 1024x436; do for e in integral largest; do
    S="--scene $sz -q --json --out /tmp/o.npy" one cd_${e}_$sz LS_DUMP_WGSL=$W/k_cand_${e}_$sz.wgsl -- --estimator $e
    L=/tmp/b/lscli_s2 S="--scene $sz -q --json --out /tmp/o.npy" one cd_s2_${e}_$sz LS_DUMP_WGSL=$W/k_s2_${e}_$sz.wgsl -- --estimator $e
    mkdir -p /tmp/var_${e}_$sz; python3 .device/variants.py $W/k_cand_${e}_$sz.wgsl /tmp/var_${e}_$sz select_visit > /dev/null; done; done
  for i in 1 2 3; do for sz in 1920x1080 1024x436; do for e in integral largest; do
    S="--scene $sz -q --json --out /tmp/o.npy" one c_base_${e}_${sz}_$i X=1 -- --estimator $e
    S="--scene $sz -q --json --out /tmp/o.npy" one c_sv_${e}_${sz}_$i LS_WGSL_OVERRIDE=/tmp/var_${e}_$sz/select_visit.wgsl -- --estimator $e
    L=/tmp/b/lscli_s2 S="--scene $sz -q --json --out /tmp/o.npy" one c_s2_${e}_${sz}_$i X=1 -- --estimator $e; done; done; done
  (timeout 40 /tmp/b/pipeline-stats $W/k_cand_*.wgsl $W/k_s2_*.wgsl /tmp/var_*/select_visit.wgsl) > $W/pstats_cand.txt 2>&1; cut -c1-700 $W/pstats_cand.txt | grep -v '^$' | head -24 ;;
wvar) # V=NAME (default fastdiv): that WGSL variant against the base kernel, both estimators, 1080p at 16 and 8 directions and 1024x436 at 16, three rounds alternating; then the driver's statistics of both (fastdiv: the kernel's divisions as reciprocals from inverseSqrt; lazy_second: the walk's second visit only where the head's does not stop it)
  V=${V:-fastdiv}
  for sd in 1920x1080:16 1920x1080:8 1024x436:16; do sz=${sd%%:*}; d=${sd##*:}; for e in integral largest; do
    S="--scene $sz -q --json --out /tmp/o.npy" one wv_${e}_${sz}_$d LS_DUMP_WGSL=$W/k_wv_${e}_${sz}_$d.wgsl -- --estimator $e --directions $d
    mkdir -p /tmp/vwv_${e}_${sz}_$d; python3 .device/variants.py $W/k_wv_${e}_${sz}_$d.wgsl /tmp/vwv_${e}_${sz}_$d $V > /dev/null; done; done
  for i in 1 2 3; do for sd in 1920x1080:16 1920x1080:8 1024x436:16; do sz=${sd%%:*}; d=${sd##*:}; for e in integral largest; do
    S="--scene $sz -q --json --out /tmp/o.npy" one w_base_${e}_${sz}_${d}_$i X=1 -- --estimator $e --directions $d
    S="--scene $sz -q --json --out /tmp/o.npy" one w_${V}_${e}_${sz}_${d}_$i LS_WGSL_OVERRIDE=/tmp/vwv_${e}_${sz}_$d/$V.wgsl -- --estimator $e --directions $d; done; done; done
  (timeout 40 /tmp/b/pipeline-stats $W/k_wv_*_1920x1080_16.wgsl /tmp/vwv_*_1920x1080_16/$V.wgsl) > $W/pstats_wv.txt 2>&1; cut -c1-700 $W/pstats_wv.txt | grep -v '^$' | head -12 ;;
order) # thread order against longest first (the default) at 1024x436, about one wave of workgroups on an H100, and at 1080p: both estimators, 16 directions, three rounds alternating
  for i in 1 2 3; do for sz in 1024x436 1920x1080; do for e in integral largest; do
    S="--scene $sz -q --json --out /tmp/o.npy" one o_lpt_${e}_${sz}_$i X=1 -- --estimator $e
    S="--scene $sz -q --json --out /tmp/o.npy" one o_thr_${e}_${sz}_$i X=1 -- --estimator $e --workgroup-order thread; done; done; done ;;
eight) # 8 directions at 1080p (slower than 16 at b17bd61): the automatic segments against 128 and 192 samples, both estimators, two rounds alternating
  for i in 1 2; do for e in integral largest; do one e_auto_${e}_$i X=1 -- --estimator $e --directions 8
    for s in 128 192; do one e_seg${s}_${e}_$i X=1 -- --estimator $e --directions 8 --segment $s; done; done; done ;;
perdir) # one direction at a time (only_dN) against segment lengths: at 8 directions directions 0 and 3 (1.3 degrees off an axis) and 4 and 7 (43.7), segments of 64, 128 and 254 (automatic); at 16 directions directions 0 (32.8 degrees off), 4 (12.2) and 8 (10.3), segments of 128 and the automatic ones; both estimators
  for e in integral largest; do for ds in 8:64 8:128 8:254 16:128 16:0; do d=${ds%%:*}; s=${ds##*:}; seg=(); [ $s = 0 ] || seg=(--segment $s)
    one pd_${e}_${d}_$s LS_DUMP_WGSL=$W/k_pd_${e}_${d}_$s.wgsl -- --estimator $e --directions $d "${seg[@]}"
    if [ $d = 8 ]; then ks="0 3 4 7"; else ks="0 4 8"; fi
    mkdir -p /tmp/vpd_${e}_${d}_$s; python3 .device/variants.py $W/k_pd_${e}_${d}_$s.wgsl /tmp/vpd_${e}_${d}_$s $(for k in $ks; do echo only_d$k; done) > /dev/null
    for k in $ks; do one pd_${e}_${d}_${s}_d$k LS_WGSL_OVERRIDE=/tmp/vpd_${e}_${d}_$s/only_d$k.wgsl -- --estimator $e --directions $d "${seg[@]}"; done; done; done ;;
drift) # segments bounded by drift (the default since 9cc001c) against --drift-visits 0 (uniform segments), 1080p at 8, 16, 32 and 64 directions and 1024x436 at 8 and 16, both estimators, two rounds alternating
  for i in 1 2; do for sd in 1920x1080:8 1920x1080:16 1920x1080:32 1920x1080:64 1024x436:8 1024x436:16; do sz=${sd%%:*}; d=${sd##*:}; for e in integral largest; do
    S="--scene $sz -q --json --out /tmp/o.npy" one dr_on_${e}_${sz}_${d}_$i X=1 -- --estimator $e --directions $d
    S="--scene $sz -q --json --out /tmp/o.npy" one dr_off_${e}_${sz}_${d}_$i X=1 -- --estimator $e --directions $d --drift-visits 0; done; done; done ;;
visits) # the drift bound's edge visits: 5300 (DRIFT_EDGE_VISITS since 9cc001c) against 6300 (32 directions' near-axis segments stay at 384) at 1080p with 8 and 32 directions, both estimators, three rounds alternating
  for i in 1 2 3; do for d in 8 32; do for e in integral largest; do for v in 5300 6300; do
    one vi_${e}_${d}_${v}_$i X=1 -- --estimator $e --directions $d --drift-visits $v; done; done; done; done ;;
headline) # the shortest call: the issue's two figures (1080p, 16 directions, both estimators), twice, and the driver's statistics of the default kernel
  one hl_int1 LS_DUMP_WGSL=$W/k1080.wgsl -- ; one hl_lar1 X=1 -- --estimator largest
  (timeout 30 /tmp/b/pipeline-stats $W/k1080.wgsl) > $W/pstats_hl.txt 2>&1; cut -c1-700 $W/pstats_hl.txt | grep -v '^$' | head -12
  one hl_int2 X=1 -- ; one hl_lar2 X=1 -- --estimator largest ;;
floor) # HEAD's kernel: the driver's statistics first, then where the time goes (the framework's floor, the stack's memory)
  one fl_base1 LS_DUMP_WGSL=$W/k1080.wgsl -- ; mkdir -p /tmp/var; python3 .device/variants.py $W/k1080.wgsl /tmp/var > /dev/null
  (timeout 40 /tmp/b/pipeline-stats /tmp/var/base.wgsl /tmp/var/private_stack.wgsl /tmp/var/nopush.wgsl /tmp/var/nodigest_nofetch.wgsl /tmp/var/cap8.wgsl /tmp/var/wgstack32.wgsl /tmp/var/noahead.wgsl) > $W/pstats_floor.txt 2>&1; cut -c1-700 $W/pstats_floor.txt | grep -v '^$' | head -30
  for i in 1 2; do for v in private_stack nopush nodigest nodigest_nofetch cap8 wgstack32 norec noahead; do one fl_${v}_$i LS_WGSL_OVERRIDE=/tmp/var/$v.wgsl -- ; done; one fl_base_$i X=1 -- ; done
  one fl_lar LS_DUMP_WGSL=$W/k1080_lar.wgsl -- --estimator largest; mkdir -p /tmp/varl; python3 .device/variants.py $W/k1080_lar.wgsl /tmp/varl private_stack > /dev/null
  one fl_lar_private LS_WGSL_OVERRIDE=/tmp/varl/private_stack.wgsl -- --estimator largest; one fl_lar2 X=1 -- --estimator largest ;;
alt) # other binaries named lscli_*.gz and lscli, default and largest, alternating; then the driver's statistics of each one's kernel
  for i in 1 2; do for b in /tmp/b/lscli /tmp/b/lscli_*; do n=$(basename $b); L=$b one ${n}_int_$i LS_DUMP_WGSL=$W/k_$n.wgsl -- ; L=$b one ${n}_lar_$i X=1 -- --estimator largest; done; done
  (timeout 40 /tmp/b/pipeline-stats $W/k_lscli*.wgsl) > $W/pstats_alt.txt 2>&1; cut -c1-700 $W/pstats_alt.txt | grep -v '^$' | head -24 ;;
normals) # lscli and every lscli_* (lscli_onestack: one stack for every receiver; lscli_twosweep: two sweeps): both estimators without and with derived normals, twice, alternating
  for i in 1 2; do for b in /tmp/b/lscli /tmp/b/lscli_*; do n=$(basename $b); L=$b one ${n}_int_$i X=1 -- ; L=$b one ${n}_lar_$i X=1 -- --estimator largest; L=$b one ${n}_nrm_$i X=1 -- --derive-normals; L=$b one ${n}_nrm_lar_$i X=1 -- --derive-normals --estimator largest; done; done ;;
dirs) # one direction at a time (only_dN: the other threads return at once), then 8 directions (4.5 ms at 0e4bf28, above 16's 3.65; its own kernel: SEGMENT_STEPS differs), whole and one at a time, and with 16's 507-sample segments and 1024
  one dr_base LS_DUMP_WGSL=$W/k1080.wgsl -- ; mkdir -p /tmp/var; python3 .device/variants.py $W/k1080.wgsl /tmp/var $(seq -f only_d%g 0 15) > /dev/null
  for d in $(seq 0 15); do one dr_only_d$d LS_WGSL_OVERRIDE=/tmp/var/only_d$d.wgsl -- ; done
  one dr_8dirs_1 LS_DUMP_WGSL=$W/k1080_8.wgsl -- --directions 8; mkdir -p /tmp/var8; python3 .device/variants.py $W/k1080_8.wgsl /tmp/var8 $(seq -f only_d%g 0 7) > /dev/null
  for d in $(seq 0 7); do one dr8_only_d$d LS_WGSL_OVERRIDE=/tmp/var8/only_d$d.wgsl -- --directions 8; done
  one dr_8dirs_2 X=1 -- --directions 8; one dr_8dirs_seg507 X=1 -- --directions 8 --segment 507; one dr_8dirs_seg1024 X=1 -- --directions 8 --segment 1024 ;;
steady) # --time-frames: frames of one prepared renderer back to back (the steady state) beside the run's single cold sweep; then HEAD's floor variants the same way
  F=${FRAMES:-60}
  one st_int16 LS_DUMP_WGSL=$W/k1080.wgsl -- --time-frames $F; one st_lar16 X=1 -- --estimator largest --time-frames $F
  one st_int8 X=1 -- --directions 8 --time-frames $F; one st_lar8 X=1 -- --directions 8 --estimator largest --time-frames $F
  mkdir -p /tmp/var; python3 .device/variants.py $W/k1080.wgsl /tmp/var > /dev/null
  for v in nopush nodigest_nofetch private_stack cap8 noahead; do one st_$v LS_WGSL_OVERRIDE=/tmp/var/$v.wgsl -- --time-frames $F; done
  for d in 32 64; do one st_int$d X=1 -- --directions $d --time-frames $F; done
  one st_seg256 X=1 -- --segment 256 --time-frames $F; one st_seg1024 X=1 -- --segment 1024 --time-frames $F; one st_whole X=1 -- --segment 0 --time-frames $F
  one st_int16_b X=1 -- --time-frames $F; one st_lar16_b X=1 -- --estimator largest --time-frames $F ;;
axis) # why near-axis directions are slow (8 directions: d0-d3 near the axes 2.9 ms alone, d4-d7 diagonal 1.0 ms): one direction with parts of its work cut out
  for D in 8 16; do
    one ax${D}_base LS_DUMP_WGSL=$W/k1080_$D.wgsl -- --directions $D; mkdir -p /tmp/var$D
    [ $D = 8 ] && ds="0 2 4" || ds="0 15"
    names=""; for d in $ds; do for v in "" +nostore +nopush +nodigest_nofetch +nowarm +cap8 +nofetch +nowalk; do names="$names only_d$d$v"; done; done
    python3 .device/variants.py $W/k1080_$D.wgsl /tmp/var$D $names > /dev/null
    for n in $names; do [ -e /tmp/var$D/$n.wgsl ] && one ax${D}_$n LS_WGSL_OVERRIDE=/tmp/var$D/$n.wgsl -- --directions $D; done
  done ;;
walkb) # the walk's loop loading 2, 4 or 8 slots before visiting them, against HEAD's, both estimators, 16 and 8 directions (and 8's slow direction 0 alone)
  for E in integral largest; do for D in 16 8; do
    one wb_${E}_${D}_base LS_DUMP_WGSL=$W/k_${E}_$D.wgsl -- --directions $D --estimator $E; mkdir -p /tmp/wb_${E}_$D
    python3 .device/variants.py $W/k_${E}_$D.wgsl /tmp/wb_${E}_$D walk2 walk4 walk8 only_d0 only_d0+walk4 > /dev/null
    for v in walk2 walk4 walk8 only_d0 only_d0+walk4; do one wb_${E}_${D}_$v LS_WGSL_OVERRIDE=/tmp/wb_${E}_$D/$v.wgsl -- --directions $D --estimator $E; done
    one wb_${E}_${D}_base2 X=1 -- --directions $D --estimator $E
  done; done
  mkdir -p $W/ir; (PSTATS_IR=$W/ir timeout 60 /tmp/b/pipeline-stats $W/k_integral_16.wgsl /tmp/wb_integral_16/walk4.wgsl) > $W/pstats_wb.txt 2>&1; cut -c1-300 $W/pstats_wb.txt | head -20 ;;
zi) # what the stack arrays' zero-initialisation costs (naga gives every function variable a null initialiser): capacities that give the same results; then the trusted module, --nearest and 384-sample segments
  for E in largest integral; do
    one zi_${E}_base LS_DUMP_WGSL=$W/k_zi_$E.wgsl -- --estimator $E --stack-memory private; mkdir -p /tmp/zi_$E
    python3 .device/variants.py $W/k_zi_$E.wgsl /tmp/zi_$E base cap64 cap128 cap512 > /dev/null
  done
  (timeout 40 /tmp/b/pipeline-stats /tmp/zi_largest/base.wgsl /tmp/zi_largest/cap128.wgsl /tmp/zi_largest/cap512.wgsl /tmp/zi_integral/base.wgsl) > $W/pstats_zi.txt 2>&1; cut -c1-700 $W/pstats_zi.txt | grep -v '^$' | head -24
  for i in 1 2; do for E in largest integral; do for v in base cap64 cap128 cap512; do one zi_${E}_${v}_$i LS_WGSL_OVERRIDE=/tmp/zi_$E/$v.wgsl -- --estimator $E --stack-memory private; done; done; done
  for E in largest integral; do one zi_${E}_trusted LS_TRUSTED=all -- --estimator $E --stack-memory private; one zi_${E}_nearest X=1 -- --estimator $E --nearest --stack-memory private; one zi_${E}_seg384 X=1 -- --estimator $E --segment 384 --stack-memory private; done ;;
storage) # the stacks in storage buffers (the GPU default since they came) against the threads' own memory, both estimators, 16, 8, 32 and 64 directions, alternating
  for D in 16 8 32 64; do for E in largest integral; do for i in 1 2; do
    one st_${E}_${D}_storage_$i X=1 -- --estimator $E --directions $D --stack-memory storage; one st_${E}_${D}_private_$i X=1 -- --estimator $E --directions $D --stack-memory private
  done; done; done ;;
evenseg) # segments of one length per part (lscli) against HEAD before them (lscli_uneven: every segment SEGMENT_STEPS long but a ray's last), both estimators, 1080p/16 at 256-507 samples (507: the automatic one), then the automatic and 384 at 8 and 32 directions and at 1024x436
  for s in ${SEGS:-507 384 448 320 256}; do for E in largest integral; do for i in 1 2; do
    one es_${E}_${s}_even_$i X=1 -- --estimator $E --segment $s; L=/tmp/b/lscli_uneven one es_${E}_${s}_uneven_$i X=1 -- --estimator $E --segment $s
  done; done; done
  for c in 1920x1080:8 1920x1080:32 1024x436:16; do for s in ${SEGS_MORE:-auto 384}; do for E in largest integral; do
    g=$([ $s = auto ] || echo "--segment $s"); a="--directions ${c#*:} --estimator $E $g"; t=${c/:/_}_${E}_$s
    S="--scene ${c%:*} -q --json --out /tmp/o.npy" one es_${t}_even X=1 -- $a; S="--scene ${c%:*} -q --json --out /tmp/o.npy" L=/tmp/b/lscli_uneven one es_${t}_uneven X=1 -- $a
  done; done; done ;;
stride) # the thread-scratch stride kept in a private variable (variant stride_private) and the pop loop's carried entry (pop_carry, largest only: the hull's chords) against the storage-stack kernel, two runs each, alternating
  for E in largest integral; do
    one sd_${E}_base LS_DUMP_WGSL=$W/k_sd_$E.wgsl -- --estimator $E; mkdir -p /tmp/sd_$E; python3 .device/variants.py $W/k_sd_$E.wgsl /tmp/sd_$E stride_private pop_carry
    vs="stride_private"; [ $E = largest ] && vs="stride_private pop_carry"
    for i in 1 2; do for v in $vs; do one sd_${E}_${v}_$i LS_WGSL_OVERRIDE=/tmp/sd_$E/$v.wgsl -- --estimator $E; done; one sd_${E}_base_$i X=1 -- --estimator $E; done
  done ;;
segcap) # the automatic segments (507 at 1080p/16, 512 at 32 and 64 directions) against at most 384, both estimators, alternating
  for D in 16 32 64; do n=$([ $D = 16 ] && echo "1 2 3" || echo "1 2"); [ $D = 64 ] && n=1; for i in $n; do for E in largest integral; do
    one sc_${E}_${D}_auto_$i X=1 -- --estimator $E --directions $D; one sc_${E}_${D}_384_$i X=1 -- --estimator $E --directions $D --segment 384
  done; done; done ;;
seg) # segment lengths on lscli, both estimators (the automatic one is about 507 at 1080p, 16 directions)
  for s in 128 256 1024; do one seg${s}_int X=1 -- --segment $s; one seg${s}_lar X=1 -- --segment $s --estimator largest; done ;;
bench)
  # The README's H100 table (override with BENCH_ARGS; BENCH_TAG names its folder, for several in one call).
  # Not quiet: the rows are in the log as they are measured, so a bench cut by its timeout still tells them.
  B=${BENCH_ARGS:-"--runs 5 --ao-sizes 1024x436,1920x1080 --ao-directions 8,16,32,64 --ao-brute 16,32,64 --ao-reference 256"}
  timeout ${BENCH_S:-330} $L bench ao $B --out $W/bench$BENCH_TAG > $W/bench$BENCH_TAG.log 2>&1; echo "bench$BENCH_TAG rc $?" | tee -a $W/res.tsv ;;
span) # the ends hull's chord span (CHORD_CELLS; 0: no chord pops) against the offset hull (the default before) at 1080p with 16, 8 and 64 directions and 1024x436 with 16, `largest`, two rounds alternating; then the driver's statistics
  for sd in 1920x1080:16 1920x1080:8 1920x1080:64 1024x436:16; do sz=${sd%%:*}; d=${sd##*:}; k=$W/k_sp_${sz}_$d.wgsl
    S="--scene $sz -q --json --out /tmp/o.npy" one sp_dump_${sz}_$d LS_DUMP_WGSL=$k -- --estimator largest --directions $d --ends-hull
    for c in 0 8 16 32 1000; do sed -E "s/^const CHORD_CELLS: f32 = [^;]*;/const CHORD_CELLS: f32 = $c.0f;/" $k > /tmp/sp_${sz}_${d}_$c.wgsl; grep -c "CHORD_CELLS: f32 = $c.0f" /tmp/sp_${sz}_${d}_$c.wgsl; done; done
  for i in 1 2; do for sd in 1920x1080:16 1920x1080:8 1920x1080:64 1024x436:16; do sz=${sd%%:*}; d=${sd##*:}
    S="--scene $sz -q --json --out /tmp/o.npy" one sp_offset_${sz}_${d}_$i X=1 -- --estimator largest --directions $d
    for c in 0 8 16 32 1000; do S="--scene $sz -q --json --out /tmp/o.npy" one sp_c${c}_${sz}_${d}_$i LS_WGSL_OVERRIDE=/tmp/sp_${sz}_${d}_$c.wgsl -- --estimator largest --directions $d --ends-hull; done; done; done
  (timeout 40 /tmp/b/pipeline-stats /tmp/sp_1920x1080_16_*.wgsl) > $W/pstats_sp.txt 2>&1; cut -c1-700 $W/pstats_sp.txt | grep -v '^$' | head -12 ;;
trust) # what the shader's runtime checks cost at 1080p with 16 directions: LS_TRUSTED=all (no loop bounding, no integer-division checks) and nobounds (also no index or buffer bounds checks, naga's Restrict clamps of runtime-indexed arrays) against the base kernel, both estimators, three rounds alternating; then nopush (the framework's floor) with and without nobounds
  for e in integral largest; do one tr_dump_$e LS_DUMP_WGSL=$W/k_tr_$e.wgsl -- --estimator $e; mkdir -p /tmp/vtr_$e; python3 .device/variants.py $W/k_tr_$e.wgsl /tmp/vtr_$e nopush > /dev/null; done
  for i in 1 2 3; do for e in integral largest; do one tr_base_${e}_$i X=1 -- --estimator $e
    for t in all nobounds; do one tr_${t}_${e}_$i LS_TRUSTED=$t -- --estimator $e; done; done; done
  for i in 1 2; do for e in integral largest; do one tr_nopush_${e}_$i LS_WGSL_OVERRIDE=/tmp/vtr_$e/nopush.wgsl -- --estimator $e
    one tr_nopush_nobounds_${e}_$i LS_TRUSTED=nobounds LS_WGSL_OVERRIDE=/tmp/vtr_$e/nopush.wgsl -- --estimator $e; done; done ;;
ends) # --ends-hull against the offset hull (the default), `largest`, 1080p at 16, 8 and 64 directions and 1024x436 at 16, three rounds alternating
  for i in 1 2 3; do for sd in 1920x1080:16 1920x1080:8 1920x1080:64 1024x436:16; do sz=${sd%%:*}; d=${sd##*:}
    S="--scene $sz -q --json --out /tmp/o.npy" one en_offset_${sz}_${d}_$i X=1 -- --estimator largest --directions $d
    S="--scene $sz -q --json --out /tmp/o.npy" one en_ends_${sz}_${d}_$i X=1 -- --estimator largest --directions $d --ends-hull; done; done ;;
lean) # the lean WGSL sweeps of variants.py (leanpoints / leanintegral: cuda_twin/lean.cu's line points for `largest` / `integral`; leanfloor: their loads and store only) against the base kernel and nopush, 1080p with 16 and 8 directions and 1024x436 with 16, both estimators, three rounds alternating; then the driver's statistics
  for e in largest integral; do lv=leanpoints; [ $e = integral ] && lv=leanintegral
  for sd in 1920x1080:16 1920x1080:8 1024x436:16; do sz=${sd%%:*}; d=${sd##*:}; k=$W/k_ln_${e}_${sz}_$d.wgsl
    S="--scene $sz -q --json --out /tmp/o.npy" one ln_dump_${e}_${sz}_$d LS_DUMP_WGSL=$k -- --estimator $e --directions $d
    mkdir -p /tmp/vln_${e}_${sz}_$d; python3 .device/variants.py $k /tmp/vln_${e}_${sz}_$d $lv leanfloor nopush > /dev/null; done; done
  for i in 1 2 3; do for sd in 1920x1080:16 1920x1080:8 1024x436:16; do sz=${sd%%:*}; d=${sd##*:}; for e in largest integral; do lv=leanpoints; [ $e = integral ] && lv=leanintegral
    S="--scene $sz -q --json --out /tmp/o.npy" one ln_base_${e}_${sz}_${d}_$i X=1 -- --estimator $e --directions $d
    for v in $lv leanfloor nopush; do S="--scene $sz -q --json --out /tmp/o.npy" one ln_${v}_${e}_${sz}_${d}_$i LS_WGSL_OVERRIDE=/tmp/vln_${e}_${sz}_$d/$v.wgsl -- --estimator $e --directions $d; done; done; done; done
  (timeout 40 /tmp/b/pipeline-stats $W/k_ln_*_1920x1080_16.wgsl /tmp/vln_*_1920x1080_16/*.wgsl) > $W/pstats_ln.txt 2>&1; cut -c1-700 $W/pstats_ln.txt | grep -v '^$' | head -20 ;;
slope) # the ends hull's chords limited by their rise (variants chordslope2, 8, 32: height units per pixel) against --ends-hull and the offset hull, `largest`, 1080p at 16, 8 and 64 directions and 1024x436 at 16, two rounds alternating
  for sd in 1920x1080:16 1920x1080:8 1920x1080:64 1024x436:16; do sz=${sd%%:*}; d=${sd##*:}; k=$W/k_cs_${sz}_$d.wgsl
    S="--scene $sz -q --json --out /tmp/o.npy" one cs_dump_${sz}_$d LS_DUMP_WGSL=$k -- --estimator largest --directions $d --ends-hull
    mkdir -p /tmp/vcs_${sz}_$d; python3 .device/variants.py $k /tmp/vcs_${sz}_$d chordslope2 chordslope8 chordslope32 > /dev/null; done
  for i in 1 2; do for sd in 1920x1080:16 1920x1080:8 1920x1080:64 1024x436:16; do sz=${sd%%:*}; d=${sd##*:}
    S="--scene $sz -q --json --out /tmp/o.npy" one cs_offset_${sz}_${d}_$i X=1 -- --estimator largest --directions $d
    S="--scene $sz -q --json --out /tmp/o.npy" one cs_ends_${sz}_${d}_$i X=1 -- --estimator largest --directions $d --ends-hull
    for v in chordslope2 chordslope8 chordslope32; do S="--scene $sz -q --json --out /tmp/o.npy" one cs_${v}_${sz}_${d}_$i LS_WGSL_OVERRIDE=/tmp/vcs_${sz}_$d/$v.wgsl -- --estimator largest --directions $d --ends-hull; done; done; done ;;
cudalean) # the card or the API: cuda_twin/lean.cu's line points for `largest` (l1f) and their loads and store alone (npl), fast math, built here with the device's nvcc, against their WGSL twins (variants leanpoints, leanfloor) in the same call, 1080p with 16 directions, two rounds
  tables $W/tab --estimator largest
  cuda l1f lean.cu -DESTIMATOR=1u & cuda npl lean.cu -DESTIMATOR=1u -DNOPUSH & wait
  k=$W/k_cl.wgsl; one cl_dump LS_DUMP_WGSL=$k -- --estimator largest; mkdir -p /tmp/vcl; python3 .device/variants.py $k /tmp/vcl leanpoints leanfloor > /dev/null
  for i in 1 2; do for n in l1f npl; do cuda_run cuda_${n}_$i $n $W/tab; done
    one cl_leanpoints_$i LS_WGSL_OVERRIDE=/tmp/vcl/leanpoints.wgsl -- --estimator largest; one cl_leanfloor_$i LS_WGSL_OVERRIDE=/tmp/vcl/leanfloor.wgsl -- --estimator largest; done
  rm -f $W/tab/*.bin ;;
cudaleanint) # cudalean for `integral`: lean.cu's line points with its dominance stack (l0f) against their WGSL twin (variant leanintegral), the tables of an `integral` run, two rounds
  tables $W/tabi; cuda l0f lean.cu -DESTIMATOR=0u
  k=$W/k_cli.wgsl; one cli_dump LS_DUMP_WGSL=$k -- ; mkdir -p /tmp/vcli; python3 .device/variants.py $k /tmp/vcli leanintegral > /dev/null
  for i in 1 2; do cuda_run cuda_l0f_$i l0f $W/tabi; one cli_leanintegral_$i LS_WGSL_OVERRIDE=/tmp/vcli/leanintegral.wgsl -- ; done
  rm -f $W/tabi/*.bin ;;
cudatwin) # the product's algorithm in CUDA on this card: cuda_twin/sweep.cu (fast math; its timing adds a finish like the crate's) over the tables of the same call against the WGSL kernel's sweep and finish, both estimators, two rounds alternating
  for e in largest integral; do n=$([ $e = largest ] && echo 1 || echo 0); tables $W/tt_$e --estimator $e; cuda tw$n sweep.cu -DESTIMATOR=${n}u; done
  for i in 1 2; do for e in largest integral; do n=$([ $e = largest ] && echo 1 || echo 0)
    cuda_run cuda_tw_${e}_$i tw$n $W/tt_$e; one tw_wgsl_${e}_$i X=1 -- --estimator $e; done; done
  rm -f $W/tt_*/*.bin ;;
pairs) # the lean sweeps with two stack slots to a vec4<u32> (variants leanintegral_pairs, leanpoints_pairs: 8 bytes a slot, as lean.cu's float2) against 16 (leanintegral, leanpoints), 1080p with 16 directions, two rounds alternating
  for e in integral largest; do one pr_dump_$e LS_DUMP_WGSL=$W/k_pr_$e.wgsl -- --estimator $e; mkdir -p /tmp/vpr_$e; done
  python3 .device/variants.py $W/k_pr_integral.wgsl /tmp/vpr_integral leanintegral leanintegral_pairs > /dev/null; python3 .device/variants.py $W/k_pr_largest.wgsl /tmp/vpr_largest leanpoints leanpoints_pairs > /dev/null
  for i in 1 2; do for v in leanintegral leanintegral_pairs; do one pr_${v}_$i LS_WGSL_OVERRIDE=/tmp/vpr_integral/$v.wgsl -- ; done
    for v in leanpoints leanpoints_pairs; do one pr_${v}_$i LS_WGSL_OVERRIDE=/tmp/vpr_largest/$v.wgsl -- --estimator largest; done; done ;;
robust) # what the driver's robust buffer access costs: lscli_norobust (wgpu-hal patched to enable neither robustBufferAccess nor robustBufferAccess2, naga's buffer checks left off as with robustness2) with LS_TRUSTED=nobounds (no naga index checks either: every access unchecked) against lscli, the default kernel for both estimators, the lean line points (variant leanpoints), their loads and store alone (leanfloor) and the framework's floor (nopush, `largest`), 1080p with 16 directions, two rounds alternating
  one rb_dump LS_DUMP_WGSL=$W/k_rb.wgsl -- --estimator largest; mkdir -p /tmp/vrb; python3 .device/variants.py $W/k_rb.wgsl /tmp/vrb leanpoints leanfloor nopush > /dev/null
  for i in 1 2; do for e in integral largest; do one rb_base_${e}_$i X=1 -- --estimator $e; L=/tmp/b/lscli_norobust one rb_norobust_${e}_$i LS_TRUSTED=nobounds -- --estimator $e; done
    for v in leanpoints leanfloor nopush; do one rb_${v}_base_$i LS_WGSL_OVERRIDE=/tmp/vrb/$v.wgsl -- --estimator largest; L=/tmp/b/lscli_norobust one rb_${v}_norobust_$i LS_TRUSTED=nobounds LS_WGSL_OVERRIDE=/tmp/vrb/$v.wgsl -- --estimator largest; done; done ;;
warm) # what the warm-ups and the push cost at 1080p with 16 directions: nowarm (no warm-up: wrong output, times it) and nopush against the base kernel, both estimators, two rounds alternating
  for e in integral largest; do one wm_base_${e}_0 LS_DUMP_WGSL=$W/k_wm_$e.wgsl -- --estimator $e; mkdir -p /tmp/vwm_$e; python3 .device/variants.py $W/k_wm_$e.wgsl /tmp/vwm_$e nowarm nopush > /dev/null; done
  for i in 1 2; do for e in integral largest; do one wm_base_${e}_$i X=1 -- --estimator $e
    for v in nowarm nopush; do one wm_${v}_${e}_$i LS_WGSL_OVERRIDE=/tmp/vwm_$e/$v.wgsl -- --estimator $e; done; done; done ;;
hang) # T=NAME (default gpu_direct_float), N runs (8) of .device/t_NAME.gz with TH test threads (4); a run still going after 6 s is a hang: its threads' names, wait channels, syscalls and kernel stacks, then it is killed
  [ -e /work/main ] || { mkdir -p /work && ln -s "$(pwd)" /work/main; }
  for i in $(seq 1 ${N:-8}); do
    CI=true /tmp/b/t_${T:-gpu_direct_float} --test-threads ${TH:-4} > $W/hang_$i.log 2>&1 & pid=$!
    for k in 1 2 3 4 5 6; do sleep 1; kill -0 $pid 2>/dev/null || break; done
    if kill -0 $pid 2>/dev/null; then
      echo "hang run $i: $(grep -c ' ok$' $W/hang_$i.log) tests ok" | tee -a $W/res.tsv
      for t in /proc/$pid/task/*; do echo "$(cat $t/comm) | $(cat $t/wchan) | $(cut -d' ' -f1 $t/syscall)"; cat $t/stack 2>/dev/null | head -4; done >> $W/hang_$i.threads
      nvidia-smi --query-gpu=utilization.gpu --format=csv,noheader >> $W/hang_$i.threads; kill -9 $pid; sleep 1
    else echo "hang run $i: done, $(grep 'test result' $W/hang_$i.log)" | tee -a $W/res.tsv; fi
  done ;;
tests)
  [ -e /work/main ] || { mkdir -p /work && ln -s "$(pwd)" /work/main; }
  for t in /tmp/b/t_*; do echo "== $t"; CI=true timeout 200 $t --test-threads 3 2>&1 | grep -v " \.\.\. ok$"; done > $W/tests.log 2>&1; grep -E "==|test result|FAILED|panicked" $W/tests.log ;;
esac; done
kill %1 2>/dev/null
cp $W/res.tsv $OUT/; cd $W && tar czf $OUT/all.tgz . && ls -la $OUT
