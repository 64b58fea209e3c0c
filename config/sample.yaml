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
  # settings differ from kitti05.yaml: a query halfway between two old frames is ~5 m from both,
  # no true loop (4 m), yet it verifies about as well as a near one; loop runs are only a few
  # frames long, so k 3 and the pose walk (no frames to walk) cost most of them. Chosen on this
  # sequence itself (a demo, not an evaluation; see "Evaluation renders" for the honest numbers).
  # Measured (TP/FP, recall): min_inliers 25: 40/6 0.656 (every false loop 4-6 m away); 40: 30/1;
  # this file (50): 24/0 0.393.
  k: 0                              # DLoopDetector: 3; verify every island
  verify_candidates: 50             # verify the island's 50 best frames (DLoopDetector: 1)
verification:
  min_inliers: 50                   # DLoopDetector: 12
  num_threads: 2              # pose work of one verification on 2 threads (same results for any value)
ground_truth:
  radius_m: 4.0
  min_gap_s: 10.0
  min_travel_m: 25.0
