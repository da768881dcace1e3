camera_matrix:
  rows: 3
  : x
