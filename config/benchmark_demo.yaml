# `loopdetect benchmark --config config/benchmark_demo.yaml --out out/benchmark_demo`: the
# benchmark suite on the repository's own data (paths relative to this file). The three
# place-recognition methods with ORB on the UKBench sample (56 images, 320x240), the 8 full-size
# UKBench images read in UKBench's own layout, and the KITTI-layout demo render (413 frames).
datasets:
  - {name: ukbench56, type: groups, images: ../test/data/ukbench56, groups: ../test/data/ukbench56/groups.tsv}
  - {name: ukbench8, type: ukbench, images: ../test/data/ukbench}
  - {name: kitti_demo, type: kitti, root: ../data/kitti_demo, sequence: "00", radius_m: 4, min_gap_s: 10, min_travel_m: 25,
     dislocal_s: 2, vocabulary: {k: 10, levels: 4, seed: 0, step: 3}}
methods: [vocabulary_tree, hashbow, hbst]
features:
  - {type: orb, num_features: 1000}
