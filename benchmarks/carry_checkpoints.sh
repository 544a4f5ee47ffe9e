#!/usr/bin/env bash
# Carry a grid's mid-fit checkpoints to the next machine through git.
#
#   bash benchmarks/carry_checkpoints.sh benchmarks/results/bciciv2b_pooled_paper [...]
#   git commit -m "In-flight checkpoints of the paper grid"   # in a scratch clone or branch
#
# Not on main: the project's repository keeps results as text, never model files.
#
# A fit's checkpoints live in OUT/checkpoints/, which .gitignore keeps out of
# the repository: on a machine that keeps its disk, the next invocation resumes
# from them. Where each session starts from a fresh clone instead (a CI-like
# sandbox, a cluster's scratch space), a fit longer than a session would never
# finish. This stages every `training_checkpoint.pt` under each OUT/checkpoints/
# (never the `.tmp` a save is writing, nor the folder's lock), and the removal
# of those git still holds whose fits have since finished (the benchmark deletes
# a fit's checkpoints once its rows are written). Commit afterwards. The files
# are read back with torch.load(weights_only=True), so a checkpoint from a
# clone runs no code. Run it while the fits run if need be: a save replaces its
# file atomically, so git reads a whole one.
set -euo pipefail
if [ "$#" -eq 0 ]; then
    echo "usage: $0 OUT [OUT ...]  (benchmark output folders)" >&2
    exit 2
fi
for out in "$@"; do
    checkpoints="$out/checkpoints"
    if [ -n "$(git ls-files -- "$checkpoints")" ]; then
        git add -u -- "$checkpoints"  # finished fits: their deletion
    fi
    if [ -d "$checkpoints" ]; then
        find "$checkpoints" -name training_checkpoint.pt -print0 | xargs -0 -r git add -f --
    fi
    echo "$checkpoints: $(git ls-files -- "$checkpoints" | wc -l) checkpoint file(s) staged"
done
