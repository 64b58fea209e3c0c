# The shipped demo sequence (data/kitti_demo): a reduced-size render along a real KITTI
# trajectory, with its vocabulary. `loopdetect run --config config/sample.yaml --out out/sample`
dataset:
  type: kitti
  root: ../data/kitti_demo   # relative paths in a config are relative to the config file
  sequence: "00"
vocabulary:
  file: ""                   # train k=10, L=5 on every 3rd frame of the sequence
  k: 10
  levels: 5
detector:
  # Verify the island's 50 best frames (DLoopDetector: 1). The pose walk (pose_walk_steps) is
  # off: this sequence keeps every ~11th KITTI frame, ~10 m apart, too coarse for it.
  verify_candidates: 50
ground_truth:
  radius_m: 4.0
  min_gap_s: 10.0
  min_travel_m: 25.0
