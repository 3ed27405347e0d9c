name: indy7_invariance_dangerous
thesis: "Fig. 5.5 (section 5.4): invariance control with a velocity-dependent danger field and the preparatory constraint"
description: >-
  Indy7-like arm, control point at the tool, the dangerous initial state: the arm stretched along +y, the object approaching the tool at 0.3 m/s along its singular direction (about -y), so A_r = 0. Repulsive constraint: the kinetostatic
  danger field (5.4.31), k1 = 0.15, k2 = 0.05, γ = 1, threshold 1; preparatory constraint (5.3.23) from
  the PSD distance with u_tar = ∂h_r/∂x/‖∂h_r/∂x‖, threshold 0.3. Input U = q̈, joint accelerations
  bounded by 40 rad/s²; nominal: PD back to the initial state. Corrective input: OSQP (5.2.15);
  dangerous initial state: the SOCP (5.3.29), analytic.
robot: indy7
q0_deg: [-90, 90, 0, 0, 0, 0]
duration: 3.0
control_points:
  - {name: tool, frame: tool}
objects:
  - name: ball
    radius: 0.05
    trajectory: {kind: singular_approach, point: tool, distance: 0.6, speed: 0.3, hint: [0, 1, 0]}
controller_defaults:
  type: invariance
  invariance:
    # the thesis's rows: no look-ahead copies of the ball (invariance.constraints.lookahead; README)
    lookahead: []
    constraints:
      - type: danger_field  # the kinetostatic danger field (5.4.31)
        k1: 0.15  # static safety distance: h_r = k1/‖x‖ ≤ 1 keeps ‖x‖ ≥ 0.15 m from the centre
        k2: 0.05
        gamma: 1.0
        eps: 0.001
        threshold: 1.0
        preparatory: {k: 0.0, lam_tar: 1.0, threshold: 0.3, weight: kinematic}
    # object_size: false: x runs to the ball's centre, as the thesis's x (a point object, section 5.3.1)
    controller: {solver: osqp, socp_solver: analytic, socp_radius: 20.0, accel_lower: -40.0, accel_upper: 40.0,
                 object_size: false}
    nominal: {q_ref: q0, kp: 4.0, kd: 4.0}
controllers:
  - {label: repulsive only, invariance: {controller: {use_preparatory: false}}, color: tab:gray}
  - {label: repulsive + preparatory, invariance: {controller: {use_preparatory: true}}, color: tab:blue}
plots: [h_r, h_p, distance, mode]
