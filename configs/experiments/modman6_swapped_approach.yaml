name: modman6_swapped_approach
thesis: "Fig. 4.12-4.13 (section 4.5.2.2): ModMan six-dof, links 2 and 5 swapped, object from -y"
description: >-
  ModMan six-dof arm (swapped topology of Fig. 4.12) with q1 = 90°, so the forearm points along -y;
  a ball approaches the control point on link 5 from -y, a near-singular direction there (the
  2-dof modules' axis offsets keep it from being exactly singular). Four control points, W = M^-1,
  nominal task: hold the start pose.
robot: modman6_swapped
q0_deg: [90, 0, 0, 0, 0, 0]
duration: 3.0
control_points:
  - {name: cp2, link: 2}
  - {name: cp4, link: 4}
  - {name: cp5, link: 5}
  - {name: cp6, frame: tool}
focus_point: cp5
objects:
  - name: ball
    radius: 0.05
    trajectory: {kind: approach, target: cp5, start_offset: [0.0, -0.7, 0.0], speed: 0.3}
controller_defaults:
  weight: dynamic
  k_r: 0.02
  k_p: 0.5
  v_danger: 2.5
  v_emergency: 6.0
  mu_threshold: {factor: 0.5}
  lam_tar: {factor: 1.2, samples: 2000}
  nominal: {kind: joint, goal: q0, gain: 1.0}
controllers:
  - {label: repulsive only, potential: null, color: tab:gray}
  - {label: repulsive + PSD, potential: psd_distance, color: tab:blue}
  - {label: repulsive + directional manipulability, potential: directional_manipulability, k_p: 0.5, color: tab:red}
  - {label: repulsive + squared directional manipulability, potential: squared_directional_manipulability, k_p: 2.0, color: tab:purple}
plots: [mu, V_r, distance, omega]
