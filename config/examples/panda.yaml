# Franka Emika Panda (7 DOF + fingers) from example-robot-data (pip install example-robot-data,
# or pip install 'spring_balance_ros[examples]'). Four zero-free-length springs from the shoulder
# (panda_link1, which only turns about the vertical axis, so the split counts it as ground) to
# the upper arm (link2, link3) and the forearm (link4, two springs), at 3-D points in the link
# frames (m). Designed with
#   spring_balance design config/examples/panda_bare.yaml -o panda.yaml --add-springs \
#     panda_link1:panda_link2,panda_link1:panda_link3,panda_link1:panda_link4,panda_link1:panda_link4
# (values rounded): they carry about 93 % of the peak gravity torque at joint 2, 88 % at joint 3
# and 84 % at joint 4 over the joint ranges, near the floor of what springs on these links can
# carry (95, 90 and 87 %). The brackets reach up to 0.39 m from the link origins (the design's
# default bound).
#
# panda_finger_joint1 (prismatic; panda_finger_joint2 mimics it) is held at 0.0 m where joint
# states omit it. No link_lengths: the shoulder's and wrist's coincident joints are
# zero-length links, which the split handles. Workspace: the URDF limits.
# Adjusters: each spring's distal eye slides on a rail (below), so that `spring_balance retune
# panda.yaml --payload-mass 1 --payload-link panda_link8` and the node's ~/retune re-tune it.
robot:
  urdf: package://example-robot-data/robots/panda_description/urdf/panda.urdf
  gravity: [0.0, 0.0, -9.81]
  hold: {panda_finger_joint1: 0.0}
springs:
  - name: s12
    stiffness: 82.0
    proximal: {link: panda_link1, point: [-0.3160, 0.3160, -0.3141]}
    distal: {link: panda_link2, point: [-0.3141, 0.3160, -0.2603]}
    # adjuster: a lead-screw slider carrying the link2 bracket's spring eye on a rail
    # pointing away from the link origin (the joint), 0.1 m in to 0.15 m out
    adjustable: [{field: distal.point, along: [-0.609, 0.612, -0.504], travel: [-0.1, 0.15]}]
  - name: s13
    stiffness: 83.0
    proximal: {link: panda_link1, point: [0.0061, 0.0633, 0.3160]}
    distal: {link: panda_link3, point: [0.2800, 0.1174, 0.3160]}
    # adjuster: a lead-screw slider carrying the link3 bracket's spring eye on a rail
    # pointing away from the link origin (the joint), 0.1 m in to 0.15 m out
    adjustable: [{field: distal.point, along: [0.639, 0.268, 0.721], travel: [-0.1, 0.15]}]
  - name: s14
    stiffness: 68.2
    proximal: {link: panda_link1, point: [-0.0091, -0.1300, 0.3928]}
    distal: {link: panda_link4, point: [-0.1016, 0.3928, 0.0152]}
    # adjuster: a lead-screw slider carrying the link4 bracket's spring eye on a rail
    # pointing away from the link origin (the joint), 0.1 m in to 0.15 m out
    adjustable: [{field: distal.point, along: [-0.25, 0.967, 0.037], travel: [-0.1, 0.15]}]
  - name: s14_2
    stiffness: 68.4
    proximal: {link: panda_link1, point: [-0.0079, -0.1291, -0.3928]}
    distal: {link: panda_link4, point: [0.0998, -0.3928, -0.0849]}
    # adjuster: a lead-screw slider carrying the link4 bracket's spring eye on a rail
    # pointing away from the link origin (the joint), 0.1 m in to 0.15 m out
    adjustable: [{field: distal.point, along: [0.241, -0.949, -0.205], travel: [-0.1, 0.15]}]
