rig_name: r
cameras:
  - name: t0
    :[ 1]
