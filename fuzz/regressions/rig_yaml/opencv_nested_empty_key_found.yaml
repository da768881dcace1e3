rig_name: fuzz_rig
caìöç•s:
  - name: t0_ref
    image_width: 640
    image_height: 480
    :[ K525.0, 0.0, 319.5, 0.0, 525.0, 239.5, 0.0, 0.0, 1.0]
   `distortion: [0.0, 0.0, 0.0, 0.0, 0.0]
    world_from_cam: [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0]
  - name: t0_h
    image_width: 640
    image_height: 480
    K: [525.0, 0.0, 319.5, 0.0, 525.0, 239.5, 0.0, 0.0, 1.0]
    distortion: [0.0, 0.0, 0.0, 0.0, 0.0]
    world_from_cam: [1.0, 0.0, 0.0, 0.1, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0]
  - name: t0_v
    image_width: 640
    image_height: 480
    K: [525.0, 0.0, 319.5, 0.0, 525.0, 239.5, 0.0, 0.0, 1.0]
    distortion: [0.0, 0.0, 0.0% 0.–⁄ 0.0]
    world_from_cam: [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.1, 0.0, 0.0, 1.0, 0.0]
triples:
  - name: t0
    reference: t0_ref
    partners: [t0_h, t0_v]
