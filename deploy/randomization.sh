#!/usr/bin/env bash
# Domain randomization against model mismatch (README "Domain
# randomization"; issue #17 item 3): a nominal policy and a policy trained
# with --randomize, same algorithm, curriculum and seed, both replayed by
# `attractor-evaluator robustness`, side by side.
#
#   deploy/randomization.sh [--out DIR] [--seed 1] [--algo ddpg] [--from SA --to LA]
#                           [--bounds 4,2] [--episodes 100] [--rollouts 200]
#                           [--randomize "delta=*0.93:1.07 alpha=*0.93:1.07 beta=*0.93:1.07 gamma=*0.93:1.07"]
#                           [--no-control] [--build DIR]
#   deploy/randomization.sh --table [--out DIR] [--csv FILE] [--figure PNG]
#
# Runs (in process, one at a time under nice -n 10; a run whose summary.json
# exists is not rerun, nor a robustness.csv that exists, so an interrupted
# experiment continues):
#   DIR/nominal     the nominal system, the basin model's reward (the default)
#   DIR/randomized  --randomize each item of --randomize (reward and s0 by the
#                   drawn system's ground truth)
#   DIR/truth       (unless --no-control) --randomize gamma=*1:1: the nominal
#                   system with the randomized runs' reward (its ground
#                   truth), to tell the reward's share from the ranges'
# then `attractor-evaluator robustness RUN --rollouts N` on each. The table:
# DIR/randomization.csv, one row per stage and perturbation with each run's
# verified success (and the classifier's), randomized - nominal, and the
# figure (--figure) per stage. ATTRACTOR_CACHE_DIR is passed through.
set -euo pipefail

here=$(cd "$(dirname "$0")/.." && pwd)
out=runs/randomization
seed=1 algo=ddpg from=SA to=LA bounds=4,2 episodes=100 rollouts=200
ranges="delta=*0.93:1.07 alpha=*0.93:1.07 beta=*0.93:1.07 gamma=*0.93:1.07"
control=1 table=0 csv_file= figure=
build=$here/build
while (($#)); do
  case $1 in
    --out) out=$2; shift 2 ;;
    --seed) seed=$2; shift 2 ;;
    --algo) algo=$2; shift 2 ;;
    --from) from=$2; shift 2 ;;
    --to) to=$2; shift 2 ;;
    --bounds) bounds=$2; shift 2 ;;
    --episodes) episodes=$2; shift 2 ;;
    --rollouts) rollouts=$2; shift 2 ;;
    --randomize) ranges=$2; shift 2 ;;
    --no-control) control=0; shift ;;
    --build) build=$2; shift 2 ;;
    --csv) csv_file=$2; shift 2 ;;
    --figure) figure=$2; shift 2 ;;
    --table) table=1; shift ;;
    -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "randomization.sh: unknown argument '$1' (--help)" >&2; exit 2 ;;
  esac
done
csv=${csv_file:-$out/randomization.csv}
learner=$build/bin/attractor-learner
evaluator=$build/bin/attractor-evaluator

train() {  # NAME ARGS...
  local name=$1
  shift
  local dir=$out/$name
  if [[ ! -f $dir/summary.json ]]; then
    rm -rf "$dir"
    echo "== train $name" >&2
    local t0=$SECONDS
    nice -n 10 "$learner" --in-process --algo "$algo" --from "$from" --to "$to" --seed "$seed" \
      --bounds "$bounds" --episodes "$episodes" --run-dir "$dir" "$@" >"$out/$name.train.log" 2>&1 ||
      { tail -5 "$out/$name.train.log" >&2; exit 1; }
    echo "$name: trained in $((SECONDS - t0)) s" >&2
  fi
  if [[ ! -f $dir/robustness.csv ]]; then
    echo "== robustness $name" >&2
    local t0=$SECONDS
    nice -n 10 "$evaluator" robustness "$dir" --rollouts "$rollouts" >"$out/$name.robustness.log" 2>&1 ||
      { tail -5 "$out/$name.robustness.log" >&2; exit 1; }
    echo "$name: robustness in $((SECONDS - t0)) s" >&2
  fi
}

# The side-by-side table from the runs' robustness.csv files.
collect() {
  local runs=(nominal randomized)
  [[ -f $out/truth/robustness.csv ]] && runs+=(truth)
  python3 - "$csv" "$out" "${runs[@]}" <<'PY'
import csv, sys
out_csv, base, runs = sys.argv[1], sys.argv[2], sys.argv[3:]
tables = {}
for r in runs:
    with open(f"{base}/{r}/robustness.csv") as f:
        tables[r] = {(row["bound"], row["perturbation"], row["parameter"], row["value"]): row
                     for row in csv.DictReader(f)}
keys = list(tables["nominal"].keys())
cols = ["bound", "perturbation", "parameter", "value"]
for r in runs:
    cols += [f"{r}_verified", f"{r}_success"]
cols += ["randomized_minus_nominal"]
if "truth" in runs:
    cols += ["randomized_minus_truth"]
cols += ["note"]
with open(out_csv + ".tmp", "w", newline="") as f:
    w = csv.writer(f)
    w.writerow(cols)
    for k in keys:
        row = list(k)
        for r in runs:
            t = tables[r].get(k)
            row += [t["verified_success"], t["success"]] if t else ["", ""]
        def v(r):
            t = tables[r].get(k)
            return float(t["verified_success"]) if t else None
        n, z = v("nominal"), v("randomized")
        row.append("" if n is None or z is None else f"{z - n:+.3f}")
        if "truth" in runs:
            c = v("truth")
            row.append("" if c is None or z is None else f"{z - c:+.3f}")
        notes = {tables[r][k]["note"] for r in runs if k in tables[r] and tables[r][k]["note"]}
        row.append("; ".join(sorted(notes)))
        w.writerow(row)
import os
os.replace(out_csv + ".tmp", out_csv)
PY
}

# The figure: verified success per condition, one panel per stage.
plot() {
  local png=$1 tmp
  tmp=$(mktemp -d)
  python3 - "$csv" "$tmp" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
bounds = []
for r in rows:
    if r["bound"] not in bounds:
        bounds.append(r["bound"])
for b in bounds:
    with open(f"{sys.argv[2]}/stage{b}.dat", "w") as f:
        k = 0
        for r in rows:
            if r["bound"] != b:
                continue
            p = r["perturbation"]
            label = {"nominal": "nominal"}.get(p, f"{r['parameter']} x{r['value']}" if p == "parameter" else f"{p} {r['value']}")
            t = r.get("truth_verified", "") or "NaN"
            f.write(f'{k} {r["nominal_verified"] or "NaN"} {r["randomized_verified"] or "NaN"} {t} "{label}"\n')
            k += 1
open(f"{sys.argv[2]}/bounds", "w").write(" ".join(bounds))
PY
  local bounds n
  bounds=$(cat "$tmp/bounds")
  n=$(wc -w <<<"$bounds")
  {
    echo "set terminal pngcairo size 1100,$((300 * n + 60)) font 'sans,9'"
    echo "set output '$png'"
    echo "set multiplot layout $n,1 title '$algo $from -> $to, seed $seed: verified success under model mismatch, nominal vs randomized ($rollouts rollouts each)'"
    echo "set termoption noenhanced; set offsets 0.7, 0.7, 0, 0"
    echo "set grid ytics; set yrange [0:1.05]; set xtics rotate by -40 left; set ylabel 'verified'; set key below horizontal; set bmargin 7"
    for b in $bounds; do
      echo "set title 'F = $b'"
      echo "plot '$tmp/stage$b.dat' using (\$1-0.15):2:xtic(5) with points pt 7 ps 1 lc rgb '#888888' title 'nominal', '' using (\$1+0.15):3 with points pt 5 ps 1 lc rgb '#cc3311' title 'randomized', '' using 1:4 with points pt 6 ps 1 lc rgb '#4477aa' title 'nominal, ground-truth reward'"
    done
    echo "unset multiplot"
  } >"$tmp/plot.gp"
  gnuplot "$tmp/plot.gp"
  rm -rf "$tmp"
  echo "figure: $png" >&2
}

if ((table)); then
  collect
  column -s, -t <"$csv"
  [[ -n $figure ]] && plot "$figure"
  exit 0
fi

mkdir -p "$out"
read -ra items <<<"$ranges"
rargs=()
for i in "${items[@]}"; do rargs+=(--randomize "$i"); done
train nominal
train randomized "${rargs[@]}"
((control)) && train truth --randomize 'gamma=*1:1'
collect
for r in nominal randomized truth; do
  [[ -f $out/$r/summary.json ]] &&
    echo "$r: wall $(python3 -c "import json,sys; print(round(json.load(open(sys.argv[1]))['wall_seconds'], 1))" "$out/$r/summary.json" 2>/dev/null || echo '?') s"
done
column -s, -t <"$csv"
[[ -n $figure ]] && plot "$figure"
exit 0
