name: approach
description: >-
  The reference distribution of the README's results table: 1,200 scenarios on the three arms
  (Indy7-like, ModMan six- and seven-dof), starts uniform within the joint limits with 30 %
  near-singular (stretched elbow, aligned wrist), one ball of 3-8 cm coming in one of five ways
  (along a control point's singular direction, toward a control point or a point of a link from a
  random direction, on a line crossing near the arm, on a smooth path through a point near a link)
  at 0.1-1.5 m/s, and the seven controllers with one robot-agnostic parameter set: the hierarchical
  controller (4.4) repulsive-only and + PSD (relative μ threshold, λ_tar = 1.2 sup λ1), invariance
  control (ch. 5, danger field) without and with the preparatory constraint, the latter also on the
  whole body (every link's closest point, coal), NEO's velocity damper and a distance CBF.
seed: 2024
scenarios: 1200
base:
  duration: 3.0          # the longest a scenario runs [s]
  after_arrival: 0.5     # each runs until its object arrives (start distance / speed) + this
  dt: 0.001
  max_distance: 1.0
  control_points:
    - {name: cp3, link: 3}
    - {name: cp5, link: 5}
    - {name: tool, frame: tool}
  controller_defaults:
    weight: dynamic
    k_r: 0.02
    k_p: 0.5
    v_danger: 2.5           # V_r = 1/distance: danger within 0.4 m of a control point
    v_emergency: 6.0        # emergency within 0.167 m
    mu_threshold: {factor: 0.5}   # relative: 0.5 sqrt(sup λ1) per control point, any robot
    lam_tar: {factor: 1.2, samples: 2000}
    nominal: {kind: joint, goal: q0, gain: 1.0}
  controllers:
    - {label: repulsive only, potential: null}
    - {label: repulsive + PSD, potential: psd_distance}
    - label: invariance
      type: invariance
      invariance:
        constraints:
          - {type: danger_field, k1: 0.15, k2: 0.05, gamma: 1.0, eps: 0.001, threshold: 1.0,
             preparatory: {k: 0.0, lam_tar: 1.0, threshold: 0.3, weight: kinematic}}
        controller: {solver: osqp, socp_solver: analytic, socp_radius: 20.0, accel_lower: -40.0,
                     accel_upper: 40.0, use_preparatory: false}
        nominal: {q_ref: q0, kp: 4.0, kd: 4.0}
    - label: invariance + preparatory
      type: invariance
      invariance:
        constraints:
          - {type: danger_field, k1: 0.15, k2: 0.05, gamma: 1.0, eps: 0.001, threshold: 1.0,
             preparatory: {k: 0.0, lam_tar: 1.0, threshold: 0.3, weight: kinematic}}
        controller: {solver: osqp, socp_solver: analytic, socp_radius: 20.0, accel_lower: -40.0,
                     accel_upper: 40.0, use_preparatory: true}
        nominal: {q_ref: q0, kp: 4.0, kd: 4.0}
    - label: invariance + preparatory (whole body)   # every link protected (coal witness points)
      type: invariance
      whole_body: true
      invariance:
        constraints:
          - {type: danger_field, k1: 0.15, k2: 0.05, gamma: 1.0, eps: 0.001, threshold: 1.0,
             preparatory: {k: 0.0, lam_tar: 1.0, threshold: 0.3, weight: kinematic}}
        controller: {solver: osqp, socp_solver: analytic, socp_radius: 20.0, accel_lower: -40.0,
                     accel_upper: 40.0, use_preparatory: true}
        nominal: {q_ref: q0, kp: 4.0, kd: 4.0}
    - {label: velocity damper, type: velocity_damper, velocity_damper: {d_i: 0.3, d_s: 0.05, xi: 1.0}}
    - {label: distance CBF, type: distance_cbf, distance_cbf: {d_safe: 0.05, alpha: 5.0}}
axes:
  robots: [indy7, modman6, modman7]
  start: {near_singular: 0.3, perturb_deg: 3.0}
  objects: {count: [1, 1], radius: [0.03, 0.08], margin: 0.1}
  approach:
    kinds: {singular: 1, point: 1, link: 1, crossing: 1, waypoints: 1}
    distance: [0.35, 0.8]
    speed: [0.1, 1.5]
    miss: [0.0, 0.15]
  sensing: {ideal: 0.25, rate: [30.0, 1000.0], latency: [0.0, 0.05], noise: [0.0, 0.005]}
  # every controller drives the same arm: joints accelerate at most 40 rad/s² (the invariance
  # controllers' input box), a velocity command (damper, CBF, chapter 4) is ramped at that rate
  actuation: {kinematic: 0.8, dynamic: 0.2, pid_rate: 4000.0, acceleration_limit: 40.0}
report:
  speed_bands: [0.4, 0.7]
  min_initial_distance: 0.02
