name: indy7_approach_all_potentials
thesis: "Fig. 4.9-4.10 (section 4.5.2.1): every Table 4.1 potential and repulsive-only, object from the singular direction"
description: >-
  The Indy7-like arm starts with its elbow stretched (q2 = -45°, all else 0): the control point on
  link 5 cannot move along the arm. A ball approaches that point along the singular direction
  (the eigenvector of the smallest eigenvalue of its manipulability matrix). The nominal task holds
  the start pose (4.4.48). Repulsive-only avoidance cannot push the point away until the ball is
  close; repulsive + PSD (W = M^-1) first turns the arm so that it can.
robot: indy7
q0_deg: [0, -45, 0, 0, 0, 0]
duration: 3.0
dt: 0.001
control_points:
  - {name: cp2, link: 2}
  - {name: cp3, link: 3}
  - {name: cp5, link: 5}
focus_point: cp5
objects:
  - name: ball
    radius: 0.05
    trajectory: {kind: singular_approach, point: cp5, distance: 0.7, speed: 0.3, hint: [1, 0, 1], stop_distance: 0.0}
controller_defaults:
  weight: dynamic
  k_r: 0.02
  k_p: 0.5
  v_danger: 2.5       # V_r = 1/distance: danger within 0.4 m of a control point
  v_emergency: 6.0    # emergency within 0.167 m
  mu_threshold: 0.2   # sqrt(u^T M^-1-weighted A u); λ1 sup of cp5 is about 0.22
  lam_tar: {factor: 1.2, samples: 2000}
  k: 1.0
  nominal: {kind: joint, goal: q0, gain: 1.0}
controllers:
  - {label: repulsive only, potential: null, color: tab:gray}
  - {label: repulsive + PSD, potential: psd_distance, color: tab:blue}
  - {label: repulsive + vector norm, potential: vector_norm, k_p: 5.0, color: tab:orange}
  - {label: repulsive + Frobenius norm, potential: frobenius_norm, k_p: 5.0, color: tab:green}
  - {label: repulsive + directional manipulability, potential: directional_manipulability, k_p: 1.0, color: tab:red}
  - {label: repulsive + squared directional manipulability, potential: squared_directional_manipulability, k_p: 5.0, color: tab:purple}
  - {label: repulsive + isotropic manipulability, potential: isotropic_manipulability, k_p: 5.0, color: tab:brown}
plots: [mu, V_r, distance, omega]
