#!/usr/bin/env bash
# Trains models/mmism-synthetic-v1.safetensors from scratch on synthetic scenes (the model card,
# models/README.md, has the numbers). One command; re-running it resumes where it stopped.
#   RUN    work folder: scenes, checkpoints, logs (default runs/synthetic-v1, git-ignored)
#   MMISM  the mmism command line (default build/mmism)
#   OUT    the weights file written at the end (default models/mmism-synthetic-v1.safetensors)
# Schedule (about 80 min on 2 quiet cores; models/README.md has what the shipped run took):
#   2d   depth, seg, pose and ego together: depth with the dense LiDAR term, the photometric
#        loss on the t-1/t+1 neighbours; the paper's learning rates.
#   ego  the ego-motion head again from its initial weights, everything else frozen, at lr 1e-4:
#        in stage 2d it drifts off at lr 1e-3 (Adam amplifies the tiny gradient the auto-mask
#        leaves it while the depth is still poor) and never recovers.
#   3d   the VoteNet branch on LiDAR points with everything 2D frozen (docs/training.md §3).
# Precision: float32 (--precision fp32), as the shipped file was trained. The trainer's default
# is bf16 on CPUs with AVX512-BF16 (faster, docs/training.md §5), which would train a close but
# different model.
set -euo pipefail
cd "$(dirname "$0")/.."
RUN=${RUN:-runs/synthetic-v1}
MMISM=${MMISM:-build/mmism}
OUT=${OUT:-models/mmism-synthetic-v1.safetensors}
THREADS=${THREADS:-2}

# Seeds: 1 trains (64 scenes x 10 frames: many rooms and people rather than long paths through
# few), 2 validates during training; the model card's held-out table uses seed 3, which
# training never sees.
echo "train_synthetic_v1: start ($(date -u +%H:%M:%S))"
[ -f "$RUN/train/.done" ] || { rm -rf "$RUN/train"; "$MMISM" synth --out "$RUN/train" --scenes 64 --frames 10 --seed 1; touch "$RUN/train/.done"; }
[ -f "$RUN/val/.done" ] || { rm -rf "$RUN/val"; "$MMISM" synth --out "$RUN/val" --scenes 3 --frames 20 --seed 2 --min-people 1; touch "$RUN/val/.done"; }

stage() {  # stage NAME TRAIN-ARGS...: runs once; resumes from its last checkpoint
  local name=$1; shift
  [ -f "$RUN/$name/.done" ] && return 0
  local resume=()
  [ -f "$RUN/$name/last.pth" ] && resume=(--resume)
  echo "train_synthetic_v1: stage $name ($(date -u +%H:%M:%S))"
  tools/train "$RUN/train" --out "$RUN/$name" "${resume[@]}" --threads "$THREADS" --seed 0 \
    --mmism "$MMISM" --val "$RUN/val" --no-progress --precision fp32 "$@"
  touch "$RUN/$name/.done"
}

stage 2d --tasks depth,seg,pose,ego --dense-lidar --batch 4 --epochs 7 --val-every 7
stage ego --init "$RUN/2d/last.pth" --tasks depth,ego --reinit head_egomotion \
  --freeze backbone_rgb,backbone_spd,head_depth --lr 1e-4 --batch 4 --epochs 1 --val-every 0
stage 3d --init "$RUN/ego/last.pth" --tasks det --det-points lidar \
  --freeze backbone_rgb,backbone_spd,neck,head_depth,head_seg --batch 4 --epochs 5 --val-every 5

tools/export "$RUN/3d/last.pth" --tasks depth,seg,pose,det,ego --fp16 --selftest --out "$OUT"
"$MMISM" verify "$OUT"
echo "train_synthetic_v1: wrote $OUT ($(date -u +%H:%M:%S))"
