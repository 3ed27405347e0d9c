# The generalized module of Fig. 3.2: six links v1..v6, five joints e1..e5, incidence (3.1.1)
# (rows v1..v6, as reconstructed: e1 = v1-v2, e2 = v2-v3, e3 = v2-v4, e4 = v4-v5, e5 = v4-v6).
# Ports on v2, v3 and v4; connected with v4 to the parent and v2, v3 to children, e2 and e3 are
# active and e1, e4, e5 inactive (section 3.1).
name: Fig32
id: 950
kind: joint
links:
  - {name: v1, mass: 0.5, com: [-0.1, 0.0, 0.0], inertia: [0.001, 0.001, 0.001, 0, 0, 0]}
  - {name: v2, mass: 1.0, com: [0.0, 0.0, 0.0], inertia: [0.002, 0.002, 0.002, 0, 0, 0]}
  - {name: v3, mass: 0.7, com: [0.1, 0.0, 0.0], inertia: [0.001, 0.001, 0.001, 0, 0, 0]}
  - {name: v4, mass: 1.2, com: [0.0, 0.0, -0.1], inertia: [0.002, 0.003, 0.002, 0, 0, 0]}
  - {name: v5, mass: 0.4, com: [0.05, 0.0, -0.2], inertia: [0.001, 0.001, 0.001, 0, 0, 0]}
  - {name: v6, mass: 0.3, com: [-0.05, 0.0, -0.2], inertia: [0.001, 0.001, 0.001, 0, 0, 0]}
joints:
  - {name: e1, type: revolute, axis: [0, 1, 0], point: [-0.05, 0, 0], torque_limit: 10}
  - {name: e2, type: revolute, axis: [1, 0, 0], point: [0.05, 0, 0], torque_limit: 10}
  - {name: e3, type: revolute, axis: [0, 0, 1], point: [0, 0, -0.05], torque_limit: 10, gear_ratio: 50, rotor_inertia: 1.0e-5}
  - {name: e4, type: prismatic, axis: [1, 0, 0], torque_limit: 10}
  - {name: e5, type: revolute, axis: [0, 1, 0], point: [-0.05, 0, -0.2], torque_limit: 10}
ports:
  - {name: p2, link: v2, xyz: [0, 0.05, 0], rpy_deg: [-90, 0, 0]}
  - {name: p3, link: v3, xyz: [0.15, 0, 0], rpy_deg: [0, 90, 0]}
  - {name: p4, link: v4, xyz: [0, 0, -0.25], rpy_deg: [180, 0, 0]}
incidence:
  - [1, 0, 0, 0, 0]
  - [1, 1, 1, 0, 0]
  - [0, 1, 0, 0, 0]
  - [0, 0, 1, 1, 1]
  - [0, 0, 0, 1, 0]
  - [0, 0, 0, 0, 1]
branches:
  1: {parent: p4, child: p2}
  2: {parent: p4, child: p3}
  3: {parent: p2, child: p4}
