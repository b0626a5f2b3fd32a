#!/usr/bin/env bash
# End-to-end timing of the ripe binary on a ~11-million-step log (the numbers in README.md).
# Usage: benches/end_to_end.sh [EPISODES]   (needs a release build: cargo build --release)
set -euo pipefail
cd "$(dirname "$0")/.."
episodes=${1:-400000}
bin=target/release/ripe
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
"$bin" generate gridworld --episodes "$episodes" --slip 0.1 --seed 3 -o "$dir/log.parquet" >/dev/null
steps=$("$bin" inspect "$dir/log.parquet" --format json | python3 -c 'import json,sys; print(json.load(sys.stdin)["steps"])')
echo "log: $episodes episodes, $steps steps, $(du -h "$dir/log.parquet" | cut -f1) (snappy)"
run() {
  local label=$1; shift
  local best=""
  for _ in 1 2 3; do
    local t0=$EPOCHREALTIME
    "$bin" "$@" >/dev/null
    local t1=$EPOCHREALTIME
    best=$(python3 -c "t=$t1-$t0; b='$best'; print(t if b=='' else min(t, float(b)))")
  done
  python3 -c "print(f'{\"$label\":<44} {$best:6.3f} s  {$steps/$best/1e6:6.1f} M steps/s')"
}
run "decode + on_policy_mc" estimate "$dir/log.parquet" --estimators on_policy_mc
run "IS, WIS, PDIS, PDWIS (eval_prob column)" estimate "$dir/log.parquet" --estimators is,wis,pdis,pdwis
run "IS, WIS, PDIS, PDWIS (policy file)" estimate "$dir/log.parquet" --estimators is,wis,pdis,pdwis --eval-policy "$dir/log.eval_policy.json"
run "all 8 estimators (two passes)" estimate "$dir/log.parquet" --eval-policy "$dir/log.eval_policy.json"
run "IS family, RIS(0) weights (pi_D by counts)" estimate "$dir/log.parquet" --estimators is,wis,pdis,pdwis --eval-policy "$dir/log.eval_policy.json" --weights ris:0
run "IS family, RIS(1) weights" estimate "$dir/log.parquet" --estimators is,wis,pdis,pdwis --eval-policy "$dir/log.eval_policy.json" --weights ris:1
for n in 2 3 5 10 full; do
  run "IS family, RIS($n) weights" estimate "$dir/log.parquet" --estimators is,wis,pdis,pdwis --eval-policy "$dir/log.eval_policy.json" --weights ris:$n
done
# Peak memory of the RIS fits (GNU time's maximum resident set size).
for n in 0 3 10 full; do
  /usr/bin/time -f "peak memory, RIS($n): %M KB" "$bin" estimate "$dir/log.parquet" --estimators is --eval-policy "$dir/log.eval_policy.json" --weights ris:$n >/dev/null
done
run "weights stage to Parquet" weights "$dir/log.parquet" -o "$dir/weights.parquet"

# pi_e from a policy file of a continuous domain (acrobot's 2x32 Gaussian network), against the
# eval_prob column of the same log.
"$bin" generate acrobot --episodes 100000 --seed 3 --truth-episodes 2 -o "$dir/acrobot.parquet" >/dev/null
steps=$("$bin" inspect "$dir/acrobot.parquet" --format json | python3 -c 'import json,sys; print(json.load(sys.stdin)["steps"])')
echo "acrobot log: $steps steps"
run "acrobot IS family (eval_prob column)" estimate "$dir/acrobot.parquet" --estimators is,wis,pdis,pdwis
run "acrobot IS family (gaussian_mlp policy file)" estimate "$dir/acrobot.parquet" --estimators is,wis,pdis,pdwis --eval-policy "$dir/acrobot.eval_policy.json"

# Generation to Parquet (sampling in parallel, encoding on its own thread), ~10 M steps each.
gen() {
  local domain=$1 episodes=$2
  # Not timed: replacing the previous run's file would count the file system's freeing of it.
  rm -f "$dir/gen.parquet"
  local t0=$EPOCHREALTIME
  local out; out=$("$bin" generate "$domain" --episodes "$episodes" --seed 1 --truth-episodes 2 -o "$dir/gen.parquet" | head -1)
  local t1=$EPOCHREALTIME
  local n; n=$(echo "$out" | sed -E 's/.*\(([0-9]+) steps\).*/\1/')
  python3 -c "t=$t1-$t0; print(f'{\"generate $domain\":<44} {t:6.3f} s  {$n/t/1e6:6.1f} M steps/s  ({$n} steps)')"
}
gen gridworld 400000
gen gridworld-pg 400000
gen gridworld-stochastic 200000
gen gridworld-rare 1400000
gen singlepath 2000000
gen mountain-car 100000
gen lds 500000
gen cliff-world 250000
gen cartpole 400000
gen cartpole-swingup 200000
gen acrobot 200000
