name: planar2_singular
thesis: "Fig. 4.6 (section 4.5.1): manipulability control of the two-dof planar arm, constant u_tar"
description: >-
  Two-link planar arm with unit links, control point at the end effector, W = I, u_tar = (0, 1),
  singular start [π/2, 0] (u_tar along the stretched arm), λ_tar = 6 (Fig. 4.6d-f). Each controller descends one preparatory potential of Table 4.1:
  q̇ = -k_p ∂V_p/∂q. Φ selects the planar velocity (v_x, v_y).
robot: planar2
q0_deg: [90, 0]
duration: 4.0
dt: 0.001
control_points:
  - {name: ee, frame: tool}
focus_point: ee
controller_defaults:
  type: preparatory
  weight: kinematic
  lam_tar: 6.0
  direction: [0.0, 1.0]
  selection: [[0, 0, 0, 1, 0, 0], [0, 0, 0, 0, 1, 0]]
  k_p: 1.0
controllers:
  - {label: PSD distance (k = 1), potential: psd_distance, k: 1.0, k_p: 2.0, color: tab:blue}
  - {label: PSD distance (k = 0), potential: psd_distance, k: 0.0, k_p: 1.0, color: tab:cyan}
  - {label: vector norm, potential: vector_norm, k_p: 0.2, color: tab:orange}
  - {label: Frobenius norm, potential: frobenius_norm, k_p: 0.1, color: tab:green}
  - {label: directional manipulability, potential: directional_manipulability, k_p: 1.0, color: tab:red}
  - {label: squared directional manipulability, potential: squared_directional_manipulability, k_p: 0.2, color: tab:purple}
plots: [mu, mu_vs_distance, lambda1, path]
