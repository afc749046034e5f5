# Smart Hoist: case study 2 of thesis ch. 4.3.2 (Fig 4.16-4.26).
#
# A carer manoeuvres a robotic patient lifter through rooms and a corridor. The robot judges
# four components: distance to walls and obstacles (critical: a collision hurts the patient),
# velocity, acceleration (a patient swinging in the sling must not be jerked) and the force
# the carer pushes with. Each sensor has its own clock: laser scanner 15 Hz, wheel odometry
# 50 Hz, handle force sensor 100 Hz; the update grid samples each causally.
#
# Invalid laser scans arrive as NaN: those steps carry no flow for the clearance arcs and are
# counted in /confidence/quality (the last valid distance is deliberately not held).
task: smart-hoist
description: Thesis ch. 4.3.2 Smart Hoist; clearance (critical), velocity, acceleration, operator force.
t_step: 0.1
tau: 0.02

observations:
  # distance (m) from the hoist to the nearest wall or obstacle in the scan
  clearance: {signal: laser/min_distance}
  # speed over ground (m/s), from the odometry velocity (vx, vy)
  speed: {signal: base/velocity, op: norm}
  # |acceleration| (m/s²), averaged over each 100 ms step to tame the odometry noise
  accel: {signal: base/acceleration, op: norm, resample: mean}
  # |force| (N) on the handle
  push: {signal: handle/force, op: norm}
  # seconds since the handle force sensor's reading last changed (its health)
  push_age: {signal: handle/force, op: age}

components:
  clearance:
    critical: true
    penalties:
      # closer than 35 cm is unsafe, 15 cm is a near-collision (Fig 4.19)
      - {observe: clearance, shape: linear, zero: 0.35, full: 0.15}
    rewards:
      - {observe: clearance, shape: linear, zero: 0.35, full: 0.5, max: 0.005}

  velocity:
    weight: 1.0
    penalties:
      # walking pace with a patient is 0.3-0.5 m/s; faster than 0.6 m/s is penalised, fully at 0.9
      - {observe: speed, shape: linear, zero: 0.6, full: 0.9, max: 0.06}
    rewards:
      - {observe: speed, shape: linear, zero: 0.6, full: 0.5, max: 0.005}

  acceleration:
    weight: 1.0
    penalties:
      # smooth starts and stops stay under 0.5 m/s²; jerks above 0.8 (fully at 1.6) swing the patient
      - {observe: accel, shape: linear, zero: 0.8, full: 1.6, max: 0.06}
    rewards:
      - {observe: accel, shape: linear, zero: 0.8, full: 0.5, max: 0.005}

  operator_force:
    weight: 0.5       # force matters, but less than how the hoist moves
    penalties:
      - {observe: push, shape: linear, zero: 30.0, full: 50.0, max: 0.06}
    rewards:
      - {observe: push, shape: linear, zero: 30.0, full: 22.0, max: 0.005}

  force_sensing:
    critical: true          # a robot must not trust a human it can no longer feel
    penalties:
      # the force sensor has not changed for more than health.stale_after (2 s): frozen or
      # stuck, the robot is blind to the operator; fully penalised 0.5 s later (φ empties in
      # about half a second, so the robot takes over before it acts on a dead reading)
      - {observe: push_age, shape: linear, zero: 2.0, full: 2.5, max: 0.25}
    rewards:
      # a live sensor changes at every sample; confidence in it returns over 10 s
      - {observe: push_age, shape: linear, zero: 1.0, full: 0.5, max: 0.01}

confidence:
  # 0 (0.2 had 0.3): with C_min 0.3 a non-critical component at its floor could not bring C
  # below c_thresh, so speeding, jerking and shoving never caused a take-over. Re-tuned in 0.3
  # on simulated operators (seeds 1-10) with the non-critical penalties at up to 0.06 a step
  # and c_thresh 0.6; validated on seeds 21-40 in docs/validation/smart-hoist.md.
  c_min: 0.0

health:
  stale_after: 2.0  # s: a signal unchanged for longer is reported in /confidence/health
  penalize: critical  # a dead sensor of a critical component costs its confidence (docs/method.md §4.1)
  penalty: 0.1       # per step while stale: the robot takes over within about a second

roles:
  c_thresh: 0.6       # tuned (0.2 had risk: moderate, 0.4): a failing non-critical component must bring C below it
