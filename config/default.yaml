# The 3-DOF planar arm of Juang, Jhuang and Chen, "Spring efficiency assessment and efficient
# use of spring methods of statically balanced planar serial manipulators with revolute joints
# only", Mech. Sci. 13, 817-830 (2022): links and masses from its Table 3, the spring
# configuration Lambda_3-1 with the stiffnesses and attachments of its Table 4 (as printed, so
# b = 0.087 and a34 = 0.2225 are rounded: the exact balance has b = 0.0871; the residual of these
# rounded values stays below 0.5 N m). The attachments its Table 2 moves for a payload on link4
# are adjustable. g = 9.8 as in the paper.
robot:
  urdf: juang2022_3dof.urdf
  base_link: link1
  gravity: [0.0, 0.0, -9.8]
  link_lengths: {link4: 0.30}   # r4 of the paper (pseudo-stiffness normalisation)
workspace:                      # degrees, Table 3
  joint1: [-20, 180]
  joint2: [-140, 140]
  joint3: [-140, 140]
payload: {link: link4, mass: 0.0, com: [0.15, 0.0, 0.0]}
springs:
  - name: s14
    law: zero_free_length
    stiffness: 3038.0
    proximal: {link: link1, a: 0.100, alpha_deg: 90}
    distal: {link: link4, b: 0.087, beta_deg: 0}
    adjustable: [a, b]
  - name: s12
    law: zero_free_length
    stiffness: 4998.0
    proximal: {link: link1, a: 0.100, alpha_deg: 90}
    distal: {link: link2, b: 0.180, beta_deg: 0}
  - name: s24
    law: zero_free_length
    stiffness: 6076.0
    proximal: {link: link2, a: 0.180, alpha_deg: 0}
    distal: {link: link4, b: 0.087, beta_deg: 0}
    adjustable: [b]
  - name: s34
    law: zero_free_length
    stiffness: 6615.0
    proximal: {link: link3, a: 0.2225, alpha_deg: 180}
    distal: {link: link4, b: 0.240, beta_deg: 180}
    adjustable: [a]
