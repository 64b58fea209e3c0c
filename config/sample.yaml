# The shipped demo sequence (data/kitti_demo): a reduced-size render along a real KITTI
# trajectory, with its vocabulary. `loopdetect run --config config/sample.yaml --out out/sample`
dataset:
  type: kitti
  root: ../data/kitti_demo   # relative paths in a config are relative to the config file
  sequence: "00"
vocabulary:
  file: ../data/kitti_demo/vocabulary.ldv   # k=10, L=5, trained on every 3rd frame of this sequence (seed 0)
  k: 10
  levels: 5
detector:
  # This sequence keeps every ~11th KITTI frame, ~10 m apart (KITTI itself: ~1 m), so the
  # settings differ from kitti05.yaml:
  # - a query halfway between two old frames is ~5 m from both, no true loop (4 m), yet it
  #   verifies about as well as a near one: the false positives are these. Near an old frame
  #   its neighbours (10 m further) keep far fewer inliers; halfway, one keeps nearly as many.
  # - loop runs are only a few frames long: k 3 (40 m of consistent queries) and the one-frame
  #   confirmation (confirm_window) cost too many of them; the pose walk has no frames to walk.
  # Measured (TP/FP, recall): verify_candidates 50 alone 37/7 0.607; this file 34/0 0.557
  # (k 1 / 2 / 3: 32/0, 30/0, 28/0).
  k: 0                              # DLoopDetector: 3; verify every island
  verify_candidates: 50             # verify the island's 50 best frames (DLoopDetector: 1)
  max_neighbour_inlier_ratio: 0.6   # reject when match-1 or match+1 keeps > 60 % of the inliers
  max_inlier_flow_px: 40            # reject matches whose inliers moved > 40 px (views far apart)
verification:
  min_inliers: 25                   # DLoopDetector: 12
  num_threads: 2              # pose work of one verification on 2 threads (same results for any value)
ground_truth:
  radius_m: 4.0
  min_gap_s: 10.0
  min_travel_m: 25.0
