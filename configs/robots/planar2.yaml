name: planar2
description: "Two-link planar arm with unit links, both joints about z (chapter 4's 2-D experiments, Fig. 4.6)"
source: "thesis section 4.5.1 (unit link lengths); masses 1 kg as thin rods (our choice, only used when W = M^-1)"
serial:
  base_link: base
  gravity: [0.0, 0.0, -9.81]  # perpendicular to the plane of motion: no effect on it
  joints:
    - {name: joint1, parent: base,  child: link1, xyz: [0.0, 0.0, 0.0], axis: [0.0, 0.0, 1.0], limit_deg: 180.0, velocity_deg_s: 180.0, effort: 100.0}
    - {name: joint2, parent: link1, child: link2, xyz: [1.0, 0.0, 0.0], axis: [0.0, 0.0, 1.0], limit_deg: 180.0, velocity_deg_s: 180.0, effort: 100.0}
  tool: {parent: link2, xyz: [1.0, 0.0, 0.0]}
  links:
    base:  {mass: 0.0}
    link1: {mass: 1.0, com: [0.5, 0.0, 0.0], inertia: [0.0001, 0.08338333, 0.08338333, 0.0, 0.0, 0.0],
            collision: [{segment: [[0, 0, 0], [1, 0, 0]], radius: 0.05}]}
    link2: {mass: 1.0, com: [0.5, 0.0, 0.0], inertia: [0.0001, 0.08338333, 0.08338333, 0.0, 0.0, 0.0],
            collision: [{segment: [[0, 0, 0], [1, 0, 0]], radius: 0.05}]}
