# ANBOT collaborative grit-blasting: case study 1 of thesis ch. 4.3.1 (Fig 4.5-4.15).
#
# A person guides the ANBOT by its handlebar and blasts a wall along a serpentine path,
# holding the blast button while blasting each pass. The robot judges four task components
# (Fig 4.14 a-d): its own manipulability, the force the operator applies, the blasting
# angle and the variation of the blasting point from its path. Manipulability is critical:
# near a singular pose the robot cannot follow the operator safely, so confidence falls to
# zero with it. The other three are weighted equally and can at worst bring confidence
# down to C_min.
#
# Each component follows the thesis's pattern (ch. 4.4.3-4.4.4): inside the range seen in
# normal blasting there is a small reward (φ recovers, slowly), beyond it a penalty rising
# linearly to τ. Penalties are larger than rewards so a lapse costs more than it earns back.
# The thresholds sit just outside what a normal operator does (fit them to your own data
# with `robconf spec fit configs/anbot-blasting.yaml normal.h5 -o fitted.yaml`).
#
# `robconf simulate anbot-blasting` writes logs with exactly these signals and this path.
task: anbot-grit-blasting
description: Thesis ch. 4.3.1 ANBOT grit-blasting; manipulability (critical), operator force, blasting angle, path variation.
t_step: 0.1        # s: the thesis's 100 ms confidence update
tau: 0.02          # largest penalty in one step: a sustained lapse empties φ in 5 s

observations:
  # μ, the robot's manipulability in its current pose (dimensionless; ~0.1 when working well)
  mu: {signal: robot/manipulability}
  # |F_H|, the magnitude of the operator's force on the handlebar (N)
  force: {signal: robot/operator_force, op: norm}
  # seconds since the force sensor's reading last changed (its health: a live, noisy sensor
  # changes at every sample; a frozen one grows old)
  force_age: {signal: robot/operator_force, op: age}
  # angle between the nozzle axis and the wall normal (deg)
  angle: {signal: robot/blast_angle}
  # distance (m) of the blasting point from the serpentine path: three 1.2 m passes joined
  # by 0.25 m links, blasted left-right-left
  path_dev:
    signal: robot/blast_point
    op: distance_to_path
    path: [[0.0, 0.0], [1.2, 0.0], [1.2, 0.25], [0.0, 0.25], [0.0, 0.5], [1.2, 0.5]]
  # the blast button (1 while blasting)
  blasting: {signal: robot/blast_button}

components:
  manipulability:
    critical: true          # near a singularity the robot cannot assist safely
    initial: 1.0
    penalties:
      # below μ = 0.06 the pose is getting singular; full penalty at 0.03 (Fig 4.7)
      - {observe: mu, shape: linear, zero: 0.06, full: 0.03}
    rewards:
      # back in the working range (μ ≥ 0.08) φ recovers at up to 0.005 a step (20 s from 0 to 1)
      - {observe: mu, shape: linear, zero: 0.06, full: 0.08, max: 0.005}

  operator_force:
    weight: 1.0
    penalties:
      # guiding takes 8-18 N; shoving the robot (above 25 N, fully at 45 N) is penalised
      - {observe: force, shape: linear, zero: 25.0, full: 45.0}
    rewards:
      - {observe: force, shape: linear, zero: 25.0, full: 18.0, max: 0.005}

  blasting_angle:
    weight: 1.0
    enabled_when: "blasting > 0.5"   # the angle only matters while grit is flowing
    penalties:
      # a nozzle tilted more than 15° from the wall normal blasts unevenly; fully bad at 30°
      - {observe: angle, shape: linear, zero: 15.0, full: 30.0}
    rewards:
      - {observe: angle, shape: linear, zero: 15.0, full: 10.0, max: 0.005}

  path_variation:
    weight: 1.0
    enabled_when: "blasting > 0.5"
    penalties:
      # more than 3 cm off the path leaves gaps or double-blasts; full penalty at 6 cm
      - {observe: path_dev, shape: linear, zero: 0.03, full: 0.06}
    rewards:
      - {observe: path_dev, shape: linear, zero: 0.03, full: 0.015, max: 0.005}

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

confidence:
  c_min: 0.3        # a perfect critical component with every other one failing leaves C = 0.3

health:
  stale_after: 2.0  # s: a signal unchanged for longer is reported in /confidence/health
  ignore: [robot/blast_button]   # a button holds its value by design

roles:
  t_horizon: 2.0
  c_thresh: 0.6     # grit-blasting is a high-risk task (thesis Table 5.1)
  omega_max: [100.0, 100.0, 100.0]
  sensitivity: {rate: 0.15, accel: 3.0}
