# The shipped demo sequence (data/kitti_demo): a reduced-size render along a real KITTI
# trajectory, with its vocabulary. `loopdetect run --config config/sample.yaml --out out/sample`
dataset:
  type: kitti
  root: data/kitti_demo
  sequence: "05"
vocabulary:
  file: ""
ground_truth:
  radius_m: 4.0
  min_gap_s: 10.0
  min_travel_m: 25.0
