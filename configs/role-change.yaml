# Blasting-path accuracy: the role-change experiment of thesis ch. 5 (Fig 5.4-5.13).
#
# A person guides the blasting robot and moves the blasting point (a laser spot on the
# wall) clockwise around a rectangular path of four sections, holding the blast button
# while blasting. The robot's confidence in the person rests on one critical component,
# the accuracy of the blasting path: the distance from the spot to the path is penalised
# beyond the error boundary and rewarded inside it (the reward R_a and penalty P_a(a) of
# Fig 5.5). The role-change method (docs/method.md §5) then suggests when the robot should take
# control (and when to hand it back).
#
# `robconf simulate role-change` writes logs that match this spec (robot/blast_point,
# robot/blast_button, robot/operator_force, the same path; `--set path=2` writes the second
# path of the experiment with this spec, its polyline replaced, in /meta attr task_spec).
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
  # Seconds since the handlebar force sensor's reading last changed (its health: a live,
  # noisy sensor changes at every sample; a frozen one grows old).
  force_age: {signal: robot/operator_force, op: age}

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

  force_sensing:
    critical: true          # a robot must not trust a human it can no longer feel
    penalties:
      # the force sensor has not changed for more than health.stale_after (2 s): frozen or
      # stuck, the robot is blind to the operator; fully penalised 0.5 s later (φ empties in
      # about half a second, so the robot takes over before it acts on a dead reading)
      - {observe: force_age, shape: linear, zero: 2.0, full: 2.5, max: 0.25}
    rewards:
      # a live sensor changes at every sample; confidence in it returns over 10 s
      - {observe: force_age, shape: linear, zero: 1.0, full: 0.5, max: 0.01}

confidence: {c_min: 0.0}              # critical components only: C = φ_accuracy · φ_force_sensing

health:
  stale_after: 2.0  # s: a signal unchanged for longer is reported in /confidence/health
  penalize: critical  # a dead sensor of a critical component costs its confidence (docs/method.md §4.1)
  penalty: 0.1       # per step while stale: the robot takes over within about a second
  ignore: [robot/blast_button]   # a button holds its value by design

roles:
  # The thesis defaults (docs/method.md §5, Fig 5.1-5.3): 2 s horizon (n_C = 20), C̄_thresh 0.5,
  # ω_max 100 for each term (order ω1, ω2, ω3), λ_Ċ = 0.15 /s (β ≈ -7.33),
  # λ_C̈ = 3.0 /s² (α ≈ -0.366); no hysteresis or dwell (the thesis's behaviour).
  t_horizon: 2.0
  c_thresh: 0.5
  omega_max: [100.0, 100.0, 100.0]
  sensitivity: {rate: 0.15, accel: 3.0}
  hysteresis: 0.0
  min_dwell: 0.0
