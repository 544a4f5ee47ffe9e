#!/usr/bin/env bash
# The Stage 1 grid of the settled BCI IV-2b table (issue 12), as resumable queues.
#
#   bash benchmarks/stage1_2b_grid.sh a   # EEGNet: arms x seeds 0-4, then its ablations
#   bash benchmarks/stage1_2b_grid.sh b   # ShallowFBCSPNet arms x seeds 0-2, then quick-budget nets
#   bash benchmarks/stage1_2b_grid.sh c   # within-subject and leave-one-subject-out
#   bash benchmarks/stage1_2b_grid.sh paper  # issue 33: the paper's recipe, EEGNet and Shallow
#
# Every command appends each finished run to its folder's results.csv and skips
# the runs already there, and every fit checkpoints each epoch, so a queue
# stopped anywhere resumes where it stopped (fits included) when started again.
# A folder is written by one invocation at a time (it is locked): to use both
# cores of a 2-core machine, run one queue with N_JOBS=2 (two fits at once, one
# torch thread each), e.g. N_JOBS=2 bash benchmarks/stage1_2b_grid.sh paper.
# The report (report.md with the claims, gains.png) is rewritten after each
# command. Data: SKEEGVID_DATA or ../shared/data.
set -euo pipefail
cd "$(dirname "$0")/.."
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
RESULTS=benchmarks/results
# STOP_BY=HH:MM: start no run expected to end after then (a session's end)
# N_JOBS=2: two fits at once in worker processes
# CHECKPOINT_DIR=DIR: the fits' checkpoints there (a folder that outlives the machine)
run() {
    skeegvid benchmark --dataset bciciv2b --threads 1 ${N_JOBS:+--n-jobs "$N_JOBS"} \
        ${STOP_BY:+--stop-by "$STOP_BY"} ${CHECKPOINT_DIR:+--checkpoint-dir "$CHECKPOINT_DIR"} "$@"
}

case "${1:-a}" in
a)
    out=$RESULTS/bciciv2b_pooled_cpu
    # plain, TLP and the compute-matched plain arm
    run --protocol pooled --budget cpu --models eegnet --pretrain all --seeds 0-4 --out $out
    # ablations (the λ=0.1 RoPE full-objective runs above are their reference),
    # seed by seed: a queue stopped early still gives every claim its first pairs
    for seed in 0 1 2; do
        run --protocol pooled --budget cpu --models eegnet --pretrain yes --seeds $seed \
            --objective ce --out $out
        run --protocol pooled --budget cpu --models eegnet --pretrain yes --seeds $seed \
            --lambda-cls 0,0.2,0.3 --out $out
        run --protocol pooled --budget cpu --models eegnet --pretrain yes --seeds $seed \
            --predictor lstm,gru,transformer --out $out
    done
    ;;
b)
    out=$RESULTS/bciciv2b_pooled_cpu
    run --protocol pooled --budget cpu --models shallow --pretrain all --seeds 0-2 --out $out
    out=$RESULTS/bciciv2b_pooled_quick_s1fix
    run --protocol pooled --budget quick --models deep4,conformer,eegvid --pretrain both \
        --seeds 0-2 --out $out
    ;;
c)
    run --protocol within --budget cpu --models eegnet,shallow --pretrain both \
        --seeds 0-2 --out $RESULTS/bciciv2b_within_cpu
    # the LOSO plain and TLP runs are issue 13's too: take those fitted there
    # (unlabeled_2b.sh loso) instead of fitting them again, and give ours back
    loso=$RESULTS/bciciv2b_loso_cpu
    python benchmarks/share_runs.py ${loso}_unlabeled $loso
    run --protocol loso --budget cpu --models eegnet,shallow --pretrain both \
        --seeds 0-2 --out $loso
    python benchmarks/share_runs.py $loso ${loso}_unlabeled
    ;;
paper)
    # the paper's recipe (issue 33): lr 3e-4 / 1e-4, patience 100, up to 10,000 epochs, no
    # learning-rate schedule; the compute-matched arm keeps patience 100 (column early_stopped)
    # seed by seed, so that a queue stopped early has whole pairs (plain, TLP, matched).
    # Its fits outlast a session: where the next one starts from a fresh clone, carry them
    # into a scratch repository (never main) with benchmarks/carry_checkpoints.sh
    for seed in 0 1 2; do
        run --protocol pooled --budget paper --models eegnet,shallow --pretrain all \
            --seeds $seed --out $RESULTS/bciciv2b_pooled_paper
    done
    ;;
*)
    echo "usage: $0 a|b|c|paper" >&2
    exit 2
    ;;
esac
