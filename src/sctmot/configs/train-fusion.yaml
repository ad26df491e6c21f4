# sctmot train fusion --config train-fusion (sctmot.train.fusion.TrainFusionConfig): stage 3, TG-STFF trained
# inside the bundled detector (backbone and neck frozen, the head fine-tuned at its own rate) on SynthSwarm clips
# and replayed real trajectories, T + 1 frames each: the recipe of the bundled -tgstff, -ima (--fusion ima) and
# -identity (--fusion identity: the head alone, the ablation's control) files:
#   sctmot train fusion --config train-fusion --data data/synthswarm/train,data/replay-train \
#     --val data/synthswarm/val --out runs/fusion/detector-tgstff.safetensors
detector: detector-nano-synthswarm
fusion: tgstff
fusion_kwargs: {}
history: 8
train_head: true         # fine-tune the head too (backbone and neck stay frozen)
head_lr: 0.00005         # the head's learning rate (null: lr)
epochs: 8
steps_per_epoch: 300
batch_size: 2
lr: 0.001
weight_decay: 0.0001
warmup_steps: 50
grad_clip: 10.0
noise: 0.1               # prior centre noise, fraction of sqrt(w h) (and log-size noise)
drop: 0.2                # share of tracklets without a prior
forecast_share: 0.5      # share of clips whose priors are the predictor's forecasts from the noisy gt history
predictor: smtp          # the tracker's motion model for those forecasts (its T = history)
ghosts: 0.1              # per kept tracklet, probability of one more prior where no UAV is
reg_weight: 5.0
val_clips: 60
cache_dir: ""            # e.g. runs/fusion/cache: keep the frozen features between runs
max_minutes: 0.0
threads: 0
seed: 0
