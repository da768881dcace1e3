# Hand-eye of the docking site's target (the format `tp_calibrate hand-eye --out` writes).
# The synthetic target's DESIGN mounting (datasets/synthetic/scenes/headcam_session.yaml: fiducials
# 0.04 m above the tool point, axes aligned); on the real arm, replace this file with the output of
#   tp_calibrate hand-eye --robot-from-tool ARM.yaml --cam-from-fiducials CAM.yaml --out FILE
fiducials_from_tool: [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, -0.04]
tool_from_fiducials: [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0.04]
