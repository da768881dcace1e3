  - a
e"
  - b
