# tb
  - id: 20
e"
  - id: 20
    : .a
