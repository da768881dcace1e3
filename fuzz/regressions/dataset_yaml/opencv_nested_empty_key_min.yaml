format: tp-dataset
objects:
  - id: 1
    : maen"x"
