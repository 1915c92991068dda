#!/usr/bin/env bash
# The Bayesian-mechanism study of docs/bayes_study.md: each variant of the mechanism (a set of
# config keys) on the same tasks, algorithms and seeds, every run a whole bdrl-launch run of
# scripts/reproduce.sh with its 300-episode tests (Bayes runs: through the selector and by the
# policy alone), each variant in its own folder <out>/<variant>; then the study report
# (scripts/bayes_study_report.py): <results>/bayes_study.md and one success plot per task.
# Finished runs are skipped, so it resumes where it stopped.
#   scripts/bayes_study.sh [--variants "plain default selector bonus critic gate kept fixed"]
#   (also: upper, kept_upper, critic_policy, policy, thompson, thompson_kept, bonus_slow,
#   bonus_select; not in the default list). `default` is what --bayes on does (bonus for the
#   off-policy algorithms, selector for PPO); `selector` is the paper's reading.
#     [--algos "sac ddpg"] [--tasks "FetchPush FetchPickAndPlace"] [--seeds "1 2"] [--jobs N]
#     [--episodes 3000] [--config configs/reproduce_fast.yaml] [--out runs/bayes_study]
#     [--results results/bayes_study] [--no-build] [--report-only]
#     [--confirm bonus [--confirm-seeds "3 4 5"]]   the report checks the study's targets for
#     that variant against plain on those seeds
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
variants="plain default selector bonus critic gate kept fixed"; algos="sac ddpg"; seeds="1 2"
tasks="FetchPush FetchPickAndPlace"; jobs=1; episodes=3000
config="$root/configs/reproduce_fast.yaml"; out="$root/runs/bayes_study"
results="$root/results/bayes_study"; pass=(); confirm=()
while [ $# -gt 0 ]; do
  case "$1" in
    --variants) variants="$2"; shift 2 ;;
    --algos) algos="$2"; shift 2 ;;
    --tasks) tasks="$2"; shift 2 ;;
    --seeds) seeds="$2"; shift 2 ;;
    --jobs) jobs="$2"; shift 2 ;;
    --episodes) episodes="$2"; shift 2 ;;
    --config) config="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --results) results="$2"; shift 2 ;;
    --confirm) confirm+=(--confirm "$2"); shift 2 ;;
    --confirm-seeds) confirm+=(--confirm-seeds "$2"); shift 2 ;;
    --no-build) pass+=(--no-build); shift ;;
    --report-only) pass+=(--report-only); shift ;;
    -h|--help) sed -n '2,16p' "$0"; exit 0 ;;
    *) echo "bayes_study.sh: unknown argument $1" >&2; exit 2 ;;
  esac
done

# The variants, as config keys (docs/method.md, "Variants of the mechanism"). Every variant that
# changes the paper's selector pins it ($S), whatever --bayes on resolves to.
variant_sets() {  # variant -> the --set arguments of its runs
  local S="--set bayes_mechanism=selector"
  case "$1" in
    plain|default) ;;
    selector) echo "$S" ;;
    kept) echo "$S --set bayes_exploration=kept" ;;
    upper) echo "$S --set uncertainty.selector=upper" ;;
    kept_upper) echo "$S --set bayes_exploration=kept --set uncertainty.selector=upper" ;;
    fixed) echo "$S --set uncertainty.fixed_dropout=true" ;;
    gate) echo "$S --set critic_gate=all" ;;
    critic) echo "$S --set uncertainty.return_target=critic" ;;
    critic_policy) echo "$S --set uncertainty.return_target=critic --set uncertainty.action_target=policy" ;;
    policy) echo "$S --set uncertainty.action_target=policy" ;;
    thompson) echo "$S --set uncertainty.selector=thompson" ;;
    thompson_kept) echo "$S --set uncertainty.selector=thompson --set bayes_exploration=kept" ;;
    bonus) echo "--set bayes_mechanism=bonus" ;;
    bonus_slow) echo "--set bayes_mechanism=bonus --set bayes_bonus_episodes=3000" ;;
    bonus_select) echo "$S --set bayes_bonus=0.3 --set critic_gate=all" ;;
    *) echo "bayes_study.sh: unknown variant $1" >&2; return 2 ;;
  esac
}

# A variant with a failed run (reproduce.sh exits 1) does not stop the others; the study's report
# is drawn from what finished and the exit status is then 1.
failed=()
for v in $variants; do
  sets=$(variant_sets "$v")
  kind=bayes
  if [ "$v" = plain ]; then kind=plain; fi
  # shellcheck disable=SC2086
  "$root/scripts/reproduce.sh" --config "$config" --algos "$algos" --variants "$kind" \
    --tasks "$tasks" --seeds "$seeds" --episodes "$episodes" --eval-algos "$algos" \
    --jobs "$jobs" --out "$out/$v" --results "$out/$v/report" $sets "${pass[@]}" ||
    failed+=("$v")
  case " ${pass[*]:-} " in *" --no-build "*) ;; *) pass+=(--no-build) ;; esac  # built once
done
python3 "$root/scripts/bayes_study_report.py" --runs "$out" --results "$results" \
  --variants "$variants" "${confirm[@]}"
if [ "${#failed[@]}" -gt 0 ]; then
  echo "bayes_study.sh: reproduce.sh failed for variant(s) ${failed[*]} (a run unfinished or" \
    "no report); the same command resumes them" >&2
  exit 1
fi
