dataset:
  type: folder
  root: "images dir/"
  poses_file: poses.csv
  pose_format: csv
  times_file: t.txt
  csv_x_column: 1
verification:
  method: exhaustive
  ratio: 0.8
run:
  pipelined: false
