# The preselected design of Jhuang, Juang, Shih and Chen, "On the Internal Counter-Torque between
# Springs in Serially Connected Statically Balanced Manipulators", Machines 11, 200 (2023):
# links of its Table 1, attachment angles of its Table 2, preselected a12 = b12 = 0.30,
# a14 = 0.30, a24 = 0.10, a34 = 0.40, b34 = 0.25 m; the stiffnesses and b14 = b24 solved from its
# balance equations (24)-(40) with g = 9.81 (its Table 3 prints k = 1001, 1014, 3649, 1828 N/m;
# the peak internal counter-torques are Z = 0, 392, 429 N m).
robot:
  urdf: jhuang2023_4link.urdf
  base_link: link1
  gravity: [0.0, 0.0, -9.81]
  link_lengths: {link4: 0.30}
workspace:
  joint1: [0, 360]
  joint2: [-180, 180]
  joint3: [-180, 180]
payload: {link: link4, mass: 0.0, com: [0.15, 0.0, 0.0]}
springs:
  - name: s12
    stiffness: 1000.62
    proximal: {link: link1, a: 0.30, alpha_deg: 90}
    distal: {link: link2, b: 0.30, beta_deg: 0}
  - name: s14
    stiffness: 1013.7
    proximal: {link: link1, a: 0.30, alpha_deg: 90}
    distal: {link: link4, b: 0.08709677419354839, beta_deg: 0}
    adjustable: [a, b]
  - name: s24
    stiffness: 3649.32
    proximal: {link: link2, a: 0.10, alpha_deg: 0}
    distal: {link: link4, b: 0.08709677419354839, beta_deg: 0}
    adjustable: [b]
  - name: s34
    stiffness: 1827.603
    proximal: {link: link3, a: 0.40, alpha_deg: 180}
    distal: {link: link4, b: 0.25, beta_deg: 180}
    adjustable: [a]
