# KITTI odometry sequence 05 (or its render along the real trajectory).
# loopdetect run --config config/kitti05.yaml --dataset-root /data/kitti --out out/kitti05
dataset:
  type: kitti
  root: /data/kitti          # ROOT/sequences/05/image_0, ROOT/poses/05.txt
  sequence: "05"
features:
  num_features: 1000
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
  k: 0                       # DLoopDetector: 3; confirm_window below is the stronger consistency check
  dislocal_s: 2.0
  direct_index_levels_up: 2
  # Improvements over DLoopDetector (k: 3, verify_candidates: 1, pose_walk_steps: 0, confirm_window: 0,
  # min_inliers: 12 reproduce it). Measured on the KITTI 00/05/06/07/08/09 renders: README "Results".
  verify_candidates: 50      # verify the island's 50 best frames, keep the most inliers
  pose_walk_steps: 30        # walk along the old path to where it passes the query (needs calib)
  pose_walk_confirm_side: true    # a side the walk reads must hold at the next old frame (00: 16 false loops -> 0)
  pose_walk_refine_crossing: true # after the crossing, on to where the old camera is straight beside (with cos 0.5: 09 6 false loops -> 0)
  pose_walk_cos: 0.5         # "behind" / "ahead": within 60 degrees of the axis
  pose_walk_essential_ransacs: 1  # the walk's steps only tell sides: 2 pose starts, not 4 (05/06/07 unchanged, 1.23x -> 1.05x ORB)
  confirm_window: 10         # report frame i's loop only when frame i+1 verifies a match within 10 frames
verification:
  method: direct_index
  ratio: 0.6
  ransac_threshold_px: 2.0
  min_inliers: 30            # DLoopDetector: 12
  seed: 0
  num_threads: 2              # pose work of one verification on 2 threads (same results for any value)
ground_truth:
  radius_m: 4.0
  min_gap_s: 10.0
  min_travel_m: 25.0
