name: indy7_static_singular
thesis: "Fig. 4.7-4.8 (section 4.5.1): manipulability control of Indy7 with u_tar from a static object"
description: >-
  Indy7-like arm at the stretched pose, a static ball on the singular direction of the control
  point on link 5, three control points (links 2, 3, 5), W = M^-1, λ_tar above the supremum of λ1
  of each point (found by search). Each controller descends one Table 4.1 potential with u_tar the
  repulsive direction of the ball (4.4.45).
robot: indy7
q0_deg: [0, -45, 0, 0, 0, 0]
duration: 3.0
control_points:
  - {name: cp2, link: 2}
  - {name: cp3, link: 3}
  - {name: cp5, link: 5}
focus_point: cp5
objects:
  - name: ball
    radius: 0.05
    trajectory: {kind: singular_approach, point: cp5, distance: 0.4, speed: 0.0, hint: [1, 0, 1]}
controller_defaults:
  type: preparatory
  weight: dynamic
  lam_tar: {factor: 1.2, samples: 2000}
  k: 1.0
controllers:
  - {label: PSD distance, potential: psd_distance, k_p: 0.5, color: tab:blue}
  - {label: vector norm, potential: vector_norm, k_p: 5.0, color: tab:orange}
  - {label: Frobenius norm, potential: frobenius_norm, k_p: 5.0, color: tab:green}
  - {label: directional manipulability, potential: directional_manipulability, k_p: 1.0, color: tab:red}
  - {label: squared directional manipulability, potential: squared_directional_manipulability, k_p: 5.0, color: tab:purple}
  - {label: isotropic manipulability, potential: isotropic_manipulability, k_p: 5.0, color: tab:brown}
plots: [mu, mu_vs_distance, lambda1]
