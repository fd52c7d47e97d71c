# Universal Robots UR5 (6 DOF) from example-robot-data (pip install example-robot-data, or pip
# install 'spring_balance_ros[examples]'). Three zero-free-length springs from the shoulder
# (shoulder_link, which only turns about the vertical axis, so the split counts it as ground)
# to the upper arm and the forearm (two), at 3-D points in the link frames (m). Designed with
#   spring_balance design config/examples/ur5_bare.yaml -o ur5.yaml --add-springs \
#     shoulder_link:upper_arm_link,shoulder_link:forearm_link,shoulder_link:forearm_link
# (values rounded): they carry about 99.7 % of the peak gravity torque of the shoulder lift and
# 98.9 % of the elbow's over the joint ranges, the floor of what springs on these links can
# carry. The brackets reach up to 0.44 m from the link origins (the design's default bound).
# Workspace: the URDF limits.
# Adjusters: each spring's distal eye slides on a rail (below), so that `spring_balance retune
# ur5.yaml --payload-mass 1 --payload-link wrist_3_link` and the node's ~/retune re-tune it.
robot:
  urdf: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
  gravity: [0.0, 0.0, -9.81]
springs:
  - name: s_shoulder_upper_arm
    stiffness: 152.0
    proximal: {link: shoulder_link, point: [0.4415, 0.4415, 0.0246]}
    distal: {link: upper_arm_link, point: [0.4415, -0.3787, 0.0090]}
    # adjuster: a lead-screw slider carrying the upper arm bracket's spring eye on a rail
    # pointing away from the link origin (the joint), 0.1 m in to 0.15 m out
    adjustable: [{field: distal.point, along: [0.759, -0.651, 0.015], travel: [-0.1, 0.15]}]
  - name: s_shoulder_forearm
    stiffness: 51.9
    proximal: {link: shoulder_link, point: [-0.4091, 0.4333, 0.2081]}
    distal: {link: forearm_link, point: [-0.3628, 0.1575, -0.0696]}
    # adjuster: a lead-screw slider carrying the forearm bracket's spring eye on a rail
    # pointing away from the link origin (the joint), 0.1 m in to 0.15 m out
    adjustable: [{field: distal.point, along: [-0.903, 0.392, -0.173], travel: [-0.1, 0.15]}]
  - name: s_shoulder_forearm_2
    stiffness: 60.0
    proximal: {link: shoulder_link, point: [0.3947, 0.4391, 0.3622]}
    distal: {link: forearm_link, point: [0.3139, -0.2954, 0.0602]}
    # adjuster: a lead-screw slider carrying the forearm bracket's spring eye on a rail
    # pointing away from the link origin (the joint), 0.1 m in to 0.15 m out
    adjustable: [{field: distal.point, along: [0.721, -0.679, 0.138], travel: [-0.1, 0.15]}]
