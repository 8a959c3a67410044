# Tz from the 2D joints at test size: a few drawn bodies, a narrow trunk, a handful of steps.
name: tzjoints-tiny
seed: 0
steps: 4
checkpoint_every: 2
keep_checkpoints: 2
log_every: 1
device: cpu
model: {width: 32, blocks: 2, dropout: 0.0}
data: {dataset: quickstart, pool_size: 16, pool_seed: 1000, batch_size: 4, num_workers: 0, shuffle_buffer: 8}
optim: {lr: 1.0e-3, warmup_steps: 1}
