rig_name: r
cameras:
  - name: t0
    image_width: 1e10
