name: s
frames:
  a:
    : x
