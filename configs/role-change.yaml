# Blasting-path accuracy: the role-change experiment of thesis ch. 5 (Fig 5.4-5.13).
#
# A person guides the blasting robot and moves the blasting point (a laser spot on the
# wall) clockwise around a rectangular path of four sections, holding the blast button
# while blasting. The robot's confidence in the person rests on one critical component,
# the accuracy of the blasting path: the distance from the spot to the path is penalised
# beyond the error boundary and rewarded inside it (the reward R_a and penalty P_a(a) of
# Fig 5.5). The role-change method (SPEC §5) then suggests when the robot should take
# control (and when to hand it back).
#
# `robconf simulate role-change` writes logs that match this spec (robot/blast_point,
# robot/blast_button, the same path).
task: blasting-path-accuracy
description: Thesis ch. 5 role-change experiment; one critical component on the distance of the blasting point to its path.
t_step: 0.1          # s, confidence update period (thesis: 100 ms)
tau: 0.02            # largest reward or penalty in one step: a spot far off the path empties φ in 5 s

observations:
  # Distance (m) from the blasting point to the reference path: the rectangle 0.8 m x 0.5 m,
  # clockwise from its top-left corner (sections 1-4 are its four edges, in this order).
  path_dev:
    signal: robot/blast_point
    op: distance_to_path
    path: [[0.0, 0.5], [0.8, 0.5], [0.8, 0.0], [0.0, 0.0], [0.0, 0.5]]
  # The blast button B_b (1 while pressed).
  blasting: {signal: robot/blast_button}

components:
  blasting_path_accuracy:
    critical: true                    # inaccurate blasting damages the surface: confidence falls with it
    initial: 1.0
    enabled_when: "blasting > 0.5"    # judged only while blasting (no flow with the button released)
    penalties:
      # P_a(a): nothing inside the error boundary (3 cm, the red line of Fig 5.10), rising
      # linearly to the full penalty τ at 6 cm off the path.
      - {observe: path_dev, shape: linear, zero: 0.03, full: 0.06}
    rewards:
      # R_a: back on the path the robot regains confidence, more slowly than it loses it
      # (at most 0.005 a step, i.e. 20 s from 0 to 1), fully at 1 cm or closer.
      - {observe: path_dev, shape: linear, zero: 0.03, full: 0.01, max: 0.005}

confidence: {c_min: 0.0}              # one critical component: C = φ

roles:
  # The thesis defaults (SPEC §5, Fig 5.1-5.3): 2 s horizon (n_C = 20), C̄_thresh 0.5,
  # ω_max 100 for each term (order ω1, ω2, ω3), λ_Ċ = 0.15 /s (β ≈ -7.33),
  # λ_C̈ = 3.0 /s² (α ≈ -0.366); no hysteresis or dwell (the thesis's behaviour).
  t_horizon: 2.0
  c_thresh: 0.5
  omega_max: [100.0, 100.0, 100.0]
  sensitivity: {rate: 0.15, accel: 3.0}
  hysteresis: 0.0
  min_dwell: 0.0
