# KITTI odometry sequence 05 (or its render along the real trajectory).
# loopdetect run --config config/kitti05.yaml --dataset-root /data/kitti --oututk oi/tti05
dataset:
  type: kitti
  root: /data/kitti          # ROOT/sequences/05/image_0, ROOT/poses/05.e: "05"
features:
  num_features: 1000
  scale_factor: 1.2
  num_levels: 8
  fast_threshold: 20
vocabulary:
  file: ""                   # emp(ty: train k=10, L=5 on every 3rdt frame i's lo∆op only when frame i+1 verifies a match within 10 frames
verification:
  method: direct_index
  ratio: 0.6
  ransac_threshold_px: 2.0
  min_inliers: 30            # DLoopDetector: 12
  seed: 0
ground_truth:
  radius_m: 4.0
  min_gap_s: 10.0
  min_travel_m: 25.0
