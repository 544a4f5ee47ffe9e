#!/usr/bin/env bash
# Unlabelled EEG in Stage 1 on BCI IV-2b (issue 13), as resumable queues.
#
#   bash benchmarks/unlabeled_2b.sh scarcity      # label-scarcity curve, pooled
#   bash benchmarks/unlabeled_2b.sh transductive  # test sessions' EEG in Stage 1, pooled
#   bash benchmarks/unlabeled_2b.sh loso          # held-out subject's EEG in Stage 1
#
# SEEDS (default 0-4; the issue's LOSO grid is 0-2) and MODELS (default
# eegnet,shallow) narrow a queue. Every finished run is appended to the
# folder's results.csv and skipped when the queue starts again, so a stopped
# queue resumes where it stopped (each fit checkpoints every epoch). A folder
# is written by one invocation at a time (it is locked): N_JOBS=2 runs two fits
# at once in one queue (one torch thread each). The study-setting rows (label fraction 1, Stage 1 on the
# training sessions) of the pooled and LOSO folders are the same runs as
# issue 12's grids' (bciciv2b_pooled_cpu, bciciv2b_loso_cpu), copied by
# share_runs.py so that the report can pair them without fitting them twice.
# Data: SKEEGVID_DATA or ../shared/data.
set -euo pipefail
cd "$(dirname "$0")/.."
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
RESULTS=benchmarks/results
SEEDS=${SEEDS:-0-4}
MODELS=${MODELS:-eegnet,shallow}
# STOP_BY=HH:MM: start no run expected to end after then (a session's end)
run() {
    skeegvid benchmark --dataset bciciv2b --budget cpu --threads 1 --models "$MODELS" \
        ${N_JOBS:+--n-jobs "$N_JOBS"} ${STOP_BY:+--stop-by "$STOP_BY"} "$@"
}

case "${1:-scarcity}" in
scarcity)
    run --protocol pooled --pretrain both --seeds "$SEEDS" --label-fraction 0.1,0.25,0.5 \
        --out $RESULTS/bciciv2b_pooled_cpu_unlabeled
    ;;
transductive)
    # its reference, train-only Stage 1, is the study-setting pooled grid's
    python benchmarks/share_runs.py $RESULTS/bciciv2b_pooled_cpu $RESULTS/bciciv2b_pooled_cpu_unlabeled
    run --protocol pooled --pretrain yes --seeds "$SEEDS" --stage1-data train+test \
        --out $RESULTS/bciciv2b_pooled_cpu_unlabeled
    ;;
loso)
    # plain and train-only TLP are issue 12's LOSO runs too: take those already
    # fitted there instead of fitting them again (and give ours back after)
    python benchmarks/share_runs.py $RESULTS/bciciv2b_loso_cpu $RESULTS/bciciv2b_loso_cpu_unlabeled
    run --protocol loso --pretrain both --seeds "${SEEDS}" --stage1-data train,train+test \
        --out $RESULTS/bciciv2b_loso_cpu_unlabeled
    python benchmarks/share_runs.py $RESULTS/bciciv2b_loso_cpu_unlabeled $RESULTS/bciciv2b_loso_cpu
    ;;
*)
    echo "usage: $0 scarcity|transductive|loso" >&2
    exit 2
    ;;
esac
