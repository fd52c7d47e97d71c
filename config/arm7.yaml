# A made-up 7-DOF non-planar arm with six springs of every law, attached by 3-D points in the
# link frames. It is not balanced: it exercises the general (non-planar) code paths, and the
# benchmarks time it.
robot:
  urdf: arm7.urdf
  gravity: [0.0, 0.0, -9.81]
workspace:
  joint7: [-180, 180]
payload: {link: tool, mass: 0.5, com: [0.0, 0.0, 0.05]}
springs:
  - name: s_base_link2
    stiffness: 900.0
    proximal: {link: link1, point: [0.0, 0.05, 0.35]}
    distal: {link: link2, point: [0.02, 0.0, 0.15]}
  - name: s_base_link3
    stiffness: 400.0
    proximal: {link: base_link, point: [0.0, 0.0, 0.4]}
    distal: {link: link3, point: [0.0, 0.03, 0.1]}
  - name: s_link2_link4
    law: linear
    stiffness: 300.0
    free_length: 0.2
    preload: 20.0
    proximal: {link: link2, point: [0.05, 0.0, 0.3]}
    distal: {link: link4, point: [0.0, 0.04, 0.12]}
  - name: s_link3_link5
    law: constant_force
    force: 40.0
    proximal: {link: link3, point: [0.0, 0.05, 0.05]}
    distal: {link: link5, point: [0.03, 0.0, 0.08]}
  - name: s_link4_link6
    law: pneumatic
    area: 3.0e-4
    aux_volume: 2.0e-4
    charge_pressure: 4.0e+5
    reference_length: 0.05
    polytropic_index: 1.4
    acts: pull
    proximal: {link: link4, point: [0.0, -0.04, 0.1]}
    distal: {link: link6, point: [0.02, 0.02, 0.04]}
  - name: s_link1_tool
    stiffness: 150.0
    proximal: {link: link1, point: [0.05, 0.0, 0.2]}
    distal: {link: tool, point: [0.0, 0.0, 0.02]}
