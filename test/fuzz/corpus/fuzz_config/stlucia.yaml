# St. Lucia (Glover et al. 2010): frames folder or webcam_video.avi + fGPS.txt.
# loopdetect run --config config/stlucia.yaml --dataset-root /data/stlucia/100909_1210 --out out/stlucia
dataset:
  type: stlucia
  root: /data/stlucia/100909_1210
features:
  num_features: 1500
  scale_factor: 1.2
  num_levels: 8
  fast_threshold: 20
vocabulary:
  file: ""                   # empty: train k=10, L=5 on every 3rd frame of the sequence itself
  k: 10
  levels: 5
  weighting: tf-idf
  scoring: l1
  seed: 0
  train_step: 3
detector:
  alpha: 0.3
  k: 3
  dislocal_s: 2.0
  direct_index_levels_up: 2
verification:
  method: direct_index
  ratio: 0.6
  ransac_threshold_px: 2.0
  min_inliers: 12
  seed: 0
  num_threads: 2              # pose work of one verification on 2 threads (same results for any value)
ground_truth:
  radius_m: 15.0
  min_gap_s: 10.0
  min_travel_m: 25.0
