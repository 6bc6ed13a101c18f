#!/bin/sh
# Table 1's Fork rows at the paper's budget (issue 21): the rebuilt Early Fork, known
# transitions, every column, MCCH tuned per row (docs/results/table1-v2-paper/tuned-used.json).
# Stages, so that a table read at any time has every cell: 5 runs a cell on the Early rows,
# then on the Late rows, then 20, then the spec's 50. Every stage resumes what is recorded
# (a run's key and seed depend on its rep, not on the number of runs), so rerunning this
# script continues where it stopped. One worker by default, as the machine is shared
# (WORKERS=2 sh scripts/table1_v2_paper.sh uses two). --allow-code-change:
# a refactor keeps the golden trees bit-identical, so records made before it stay valid (a
# change to the algorithm on purpose would need --fresh instead).
#
#     nohup sh scripts/table1_v2_paper.sh > /work/notes/table1-v2-paper.log 2>&1 &
#
# To leave the machine to other work, lower the job's priority for its whole session: Linux's
# autogroup scheduling shares the CPU between sessions first, so under setsid `nice -n 19`
# alone still takes half of a two-core machine from a test run in another session;
# `echo 19 > /proc/PID/autogroup` (PID: the script's) makes the session yield to the others.
set -e
cd "$(dirname "$0")/.."
WORKERS="${WORKERS:-1}"
EARLY=Early4-30,Early5-30,Early4-50,Early5-50
LATE=Late4-30,Late5-30,Late4-50,Late5-50
for runs in 5 20 50; do
  for rows in $EARLY $LATE; do
    echo "$(date -u +%FT%TZ) fork_runs=$runs groups=$rows"
    .venv/bin/arlkit reproduce table1 --budget paper --groups "$rows" --set fork_runs=$runs --workers "$WORKERS" \
      --tuned docs/results/table1-v2-paper/tuned-used.json --out docs/results/table1-v2-paper --quiet --no-rerun --allow-code-change
  done
done
