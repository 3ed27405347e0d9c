name: indy7
description: "Indy7-like six-dof arm (Neuromeka Indy7 kinematic and inertial parameters)"
source: >-
  Published Indy7 parameters, public repository neuromeka-robotics/indy-ros2 at commit
  4c6c2e2f52172ddc4224fcd8fdf596b59fb949ca (2023-08-28), files
  indy_description/urdf/config/indy7/{kinematics,joint_limits,physical_parameters}.yaml
  (BSD-3-Clause), copied here from the project's reference sheet. Collision cylinders are our
  approximation (segments between joint origins), not the vendor's meshes. Rotor inertia and gear
  ratio are not published: left at 0 and 1. The `visual` shapes are drawn only (never collided with):
  joint housings coaxial with each axis, 3 mm wider than the tubes they join, closing the gaps
  between the collision segments (up to 33 mm) so that the arm looks closed; coloured by actuator
  size (effort 432 / 197 / 80 N m: joint_large / joint_medium / joint_small).
serial:
  base_link: link0
  joints:
    - {name: joint0, parent: link0, child: link1, xyz: [0.0, 0.0, 0.0775],   rpy: [0.0, 0.0, 0.0],                  limit_deg: 175.0, velocity_deg_s: 150.0, effort: 431.97}
    - {name: joint1, parent: link1, child: link2, xyz: [0.0, -0.109, 0.222],  rpy: [1.570796327, 1.570796327, 0.0],  limit_deg: 175.0, velocity_deg_s: 150.0, effort: 431.97}
    - {name: joint2, parent: link2, child: link3, xyz: [-0.45, 0.0, -0.0305], rpy: [0.0, 0.0, 0.0],                  limit_deg: 175.0, velocity_deg_s: 150.0, effort: 197.23}
    - {name: joint3, parent: link3, child: link4, xyz: [-0.267, 0.0, -0.075], rpy: [-1.570796327, 0.0, 1.570796327], limit_deg: 175.0, velocity_deg_s: 180.0, effort: 79.79}
    - {name: joint4, parent: link4, child: link5, xyz: [0.0, -0.114, 0.083],  rpy: [1.570796327, 1.570796327, 0.0],  limit_deg: 175.0, velocity_deg_s: 180.0, effort: 79.79}
    - {name: joint5, parent: link5, child: link6, xyz: [-0.168, 0.0, 0.069],  rpy: [-1.570796327, 0.0, 1.570796327], limit_deg: 215.0, velocity_deg_s: 180.0, effort: 79.79}
  tool: {parent: link6, xyz: [0.0, 0.0, 0.06], rpy: [0.0, 0.0, 0.0]}
  links:
    # inertia: [ixx, iyy, izz, ixy, iyz, ixz] about the COM, in link axes
    link0: {mass: 1.6703078,   com: [0.00131966, -0.00000218, 0.03212832],  inertia: [0.00661309, 0.00644765, 0.00792090, 0.00000183, -0.00000027, 0.00002695],
            collision: [{segment: [[0, 0, 0], [0, 0, 0.0775]], radius: 0.08}]}
    link1: {mass: 11.44444535, com: [-0.00023749, -0.04310313, 0.13245396], inertia: [0.35065005, 0.30479800, 0.06003147, 0.00011931, -0.10984447, -0.00037553],
            collision: [{segment: [[0, 0, 0.02], [0, 0, 0.222]], radius: 0.075}, {segment: [[0, 0, 0.222], [0, -0.109, 0.222]], radius: 0.07}],
            visual: [{segment: [[0, 0, 0], [0, 0, 0.04]], radius: 0.078, material: joint_large}]}
    link2: {mass: 5.84766553,  com: [-0.29616699, 0.00002254, 0.04483069],  inertia: [0.03599743, 0.72293306, 0.70024119, -0.00004693, 0.00000176, -0.05240346],
            collision: [{segment: [[0, 0, 0.035], [-0.45, 0, 0.035]], radius: 0.065}],
            visual: [{segment: [[0, 0, -0.04], [0, 0, 0.1]], radius: 0.078, material: joint_large}]}
    link3: {mass: 2.68206064,  com: [-0.16804016, 0.00021421, -0.07000383], inertia: [0.01617210, 0.11364055, 0.10022522, -0.00011817, -0.00004371, 0.03341882],
            collision: [{segment: [[0, 0, -0.07], [-0.267, 0, -0.07]], radius: 0.055}],
            visual: [{segment: [[0, 0, -0.125], [0, 0, 0.1305]], radius: 0.068, material: joint_medium}]}
    link4: {mass: 2.12987371,  com: [-0.00026847, -0.07098440, 0.07649128], inertia: [0.02798891, 0.01443076, 0.01496211, 0.00003893, -0.01266296, -0.00004768],
            collision: [{segment: [[0, 0, 0.083], [0, -0.114, 0.083]], radius: 0.05}],
            visual: [{segment: [[0, 0, -0.01], [0, 0, 0.133]], radius: 0.058, material: joint_small}]}
    link5: {mass: 2.22412271,  com: [-0.09796232, -0.00023114, 0.06445892], inertia: [0.01105297, 0.03698291, 0.02754795, 0.00005517, -0.00003740, -0.01481977],
            collision: [{segment: [[0, 0, 0.069], [-0.168, 0, 0.069]], radius: 0.05}],
            visual: [{segment: [[0, 0, -0.01], [0, 0, 0.119]], radius: 0.053, material: joint_small}]}
    link6: {mass: 0.38254932,  com: [0.00008147, -0.00046556, 0.03079097],  inertia: [0.00078982, 0.00079764, 0.00058319, -0.00000034, -0.00000508, 0.00000083],
            collision: [{segment: [[0, 0, 0.0], [0, 0, 0.06]], radius: 0.045}],
            visual: [{segment: [[0, 0, -0.02], [0, 0, 0.02]], radius: 0.053, material: joint_small}]}
