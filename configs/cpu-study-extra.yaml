# More training renders for the cpu-study models: the cpu-study settings with another seed, every
# sample in the train split, so training on both folders doubles the renders while cpu-study's
# test split stays as it is (blade train-keypoints --data data/cpu-study data/cpu-study-extra).
#   bedlamcc generate --config cpu-study-extra --out data/cpu-study-extra --workers 2
name: bedlamcc-cpu-study-extra
seed: 5
num_samples: 2200
shard_size: 100
splits: {train: 1.0, val: 0.0, test: 0.0}
render:
  hdri_rotation: hdri            # as cpu-study was rendered
  resolution: [128, 128]
  samples: 8
  denoise: false
  device: cpu
body:
  model: anny
  pose:                     # the original nine archetypes, as cpu-study's
    mix: {archetype: 1.0}
    archetypes: {standing: 3.0, walking: 2.0, sitting: 1.5, sitting_floor: 0.5, crouching: 1.0,
                 kneeling: 0.5, reaching: 1.0, waving: 1.0, selfie: 1.0}
    balance: false
    noise_deg: 8.0
