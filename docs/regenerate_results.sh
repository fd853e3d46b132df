#!/usr/bin/env bash
# Regenerate every number of docs/results.md, docs/real_terrain.md, docs/robustness.md,
# docs/leaderboard.md (and docs/learned_teams.md's tests), the tables of docs/training.md and
# README.md's results table from
# scratch (about 25 min on 2 cores), then
# ship the episodes behind them to docs/data/ (docs/ship_data.py: one .jsonl.gz per run and
# docs/data/manifest.json), which tests/test_published.py recomputes the pages from, and draw
# the pages' time-to-find figures from them (wisar-summary --plot). Each command is also
# printed beside its table. WORKERS=N sets the worker processes (default 2).
# The test of the shipped team19 checkpoint on its unseen terrains (docs/training.md's 19/10/6-robot
# tables; about 4 min on 2 cores) runs too; TEAM19=0 skips it (its shipped episodes stay).
set -euo pipefail
cd "$(dirname "$0")/.."
W=${WORKERS:-2}
run() { echo "+ $*"; "$@" --workers "$W" --no-progress; }
run wisar-eval --policy basic_motion --policy nonprobabilistic --policy sweep --policy random --out results/policies
run wisar-eval --policy basic_motion --policy nonprobabilistic --policy random --rays 40 --out results/vb
run wisar-eval --target-speed 0.17 --target-heading-deg -150 --episodes 100 --out results/sec6
run wisar-eval --policy basic_motion --policy nonprobabilistic --policy random --robots 6 --out results/robots6
run wisar-eval --policy ppo:training/checkpoints/ppo_paper6_8M --out results/ppo6_8M
run wisar-eval --policy ppo:training/checkpoints/ppo_paper6 --out results/ppo6_final
run python -m baselines.studies vb --episodes 100 --out results/study_vb --overwrite
run python -m baselines.studies rays --episodes 200 --out results/study_rays --overwrite
run python -m baselines.studies rays --policy basic_motion_follow_curve --scenarios paper_example likely_direction --episodes 200 --out results/study_rays_follow --overwrite
run python -m baselines.studies table2-hypotheses --episodes 100 --out results/study_table2 --overwrite
run python -m baselines.studies.robustness --out results/robustness --overwrite
cp results/robustness/robustness.png docs/figures/robustness.png  # the page's figure
A=training/checkpoints/anysize
S=training/checkpoints/from_strategy
run python -m baselines.evaluation.benchmark --policy basic_motion --policy nonprobabilistic --policy random --policy ppo:training/checkpoints/team19 --policy ppo:training/checkpoints/ppo_paper6 --policy ppo:training/checkpoints/ppo_paper6_8M --policy ppo:$A/ippo_s0 --policy ppo:$A/ippo_s1 --policy ppo:$A/ippo_s2 --policy ppo:$A/mappo_s0 --policy ppo:$A/mappo_s1 --policy ppo:$A/lstm_s0 --policy ppo:$A/lstm_s1 --policy ppo:$A/pool19_s0 --policy ppo:$A/terrains8_s0 --policy ppo:$S/res_s0 --policy ppo:$S/res_s1 --policy ppo:$S/res_s2 --policy ppo:$S/res_s3 --policy ppo:$S/res_s4 --policy ppo:$S/dagger_s0 --policy ppo:$S/dagger_ft_s0 --out results/benchmark --overwrite
run python -m baselines.evaluation.benchmark --policy ppo:training/checkpoints/from_strategy_gru/res_gru_s0 --out results/memory_test --overwrite
run python -m baselines.evaluation.benchmark --task arizona-cases --policy basic_motion --policy nonprobabilistic --policy random --policy ppo:training/checkpoints/team19 --policy ppo:training/checkpoints/ppo_paper6 --policy ppo:training/checkpoints/ppo_paper6_8M --policy ppo:$A/ippo_s0 --policy ppo:$A/ippo_s1 --policy ppo:$A/ippo_s2 --policy ppo:$A/mappo_s0 --policy ppo:$A/mappo_s1 --policy ppo:$A/lstm_s0 --policy ppo:$A/lstm_s1 --policy ppo:$A/pool19_s0 --policy ppo:$A/terrains8_s0 --policy ppo:$S/res_s0 --policy ppo:$S/res_s1 --policy ppo:$S/res_s2 --policy ppo:$S/res_s3 --policy ppo:$S/res_s4 --policy ppo:$S/dagger_s0 --policy ppo:$S/dagger_ft_s0 --out results/arizona_cases --overwrite
echo "+ python docs/make_real_terrain.py results --workers $W"
python docs/make_real_terrain.py results --workers "$W"
if [ "${TEAM19:-1}" = 1 ]; then
  T19=(python -m training.protocol training/checkpoints/team19 --checkpoint . --robots 6 10 19 --out results/team19_test --overwrite --workers "$W")
  mkdir -p results/team19_test
  echo "${T19[*]}" > results/team19_test/command.txt
  echo "+ ${T19[*]}"
  "${T19[@]}"
fi
echo "+ python docs/ship_data.py results"
python docs/ship_data.py results
# the time-to-find figures of the pages, from the shipped episodes
fig() { echo "+ wisar-summary $*"; wisar-summary "$@" --overwrite > /dev/null; }
fig docs/data/policies.jsonl.gz --plot docs/figures/time_to_find_cdf.png
fig docs/data/robots6.jsonl.gz docs/data/ppo6_8M.jsonl.gz docs/data/ppo6_final.jsonl.gz --plot docs/figures/time_to_find_robots6.png
if [ -f docs/data/team19_test.jsonl.gz ]; then
  fig docs/data/team19_test.jsonl.gz --robots 19 --plot docs/figures/time_to_find_team19.png
fi
