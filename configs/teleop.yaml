# Teleoperation: case study 3 of thesis ch. 4.3.3 (Fig 4.27-4.36).
#
# An operator moves a robotic arm's end-effector through a contact task with a Phantom Omni.
# The robot judges three components: progress through the task, the tactile feedback
# (contact force; critical: pressing hard damages the part or the tool) and the operator's
# control input (Δ of Fig 4.33: how fast and how steadily the stylus moves). The arm reports
# at 100 Hz, the Omni at 500 Hz.
task: teleop-contact-task
description: Thesis ch. 4.3.3 teleoperation with a Phantom Omni; progress, tactile feedback (critical), control.
t_step: 0.1
tau: 0.02

observations:
  # fraction of the task done (0..1)
  progress: {signal: arm/progress}
  # progress per second, from the mean of each 100 ms (the raw signal is noisy at 100 Hz)
  progress_rate: {signal: arm/progress, op: rate, resample: mean}
  # contact force at the end-effector (N), the tactile feedback
  contact: {signal: arm/contact_force}
  # seconds since the contact force sensor's reading last changed (its health)
  contact_age: {signal: arm/contact_force, op: age}
  # stylus speed (m/s), averaged over each step
  stylus_speed: {signal: omni/velocity, op: norm, resample: mean}
  # unsteadiness of the input: SD of the vertical stylus velocity over the last 0.5 s of raw samples
  stylus_jitter: {signal: "omni/velocity[2]", op: moving_std, window: 0.5}

components:
  progress:
    weight: 1.0
    # judged while the task is under way (not before the first move or after completion)
    enabled_when: "progress > 0.005 and progress < 0.995"
    penalties:
      # the usual pace is ~0.02 /s (50 s for the task); below half of it the operator is stalling
      - {observe: progress_rate, shape: linear, zero: 0.01, full: 0.0, max: 0.05}
    rewards:
      - {observe: progress_rate, shape: linear, zero: 0.01, full: 0.015, max: 0.005}

  tactile_feedback:
    critical: true
    penalties:
      # 2-5 N is a light, steady contact; above 8 N (fully at 15 N) the part is at risk (Fig 4.31)
      - {observe: contact, shape: linear, zero: 8.0, full: 15.0}
    rewards:
      - {observe: contact, shape: linear, zero: 8.0, full: 5.0, max: 0.005}

  control:
    weight: 1.0
    penalties:
      # erratic input: stylus faster than 7 cm/s ...
      - {observe: stylus_speed, shape: linear, zero: 0.07, full: 0.12, max: 0.05}
      # ... or shaking (SD of the vertical velocity above 2 cm/s, fully at 5 cm/s)
      - {observe: stylus_jitter, shape: linear, zero: 0.02, full: 0.05, max: 0.05}
    rewards:
      - {observe: stylus_speed, shape: linear, zero: 0.07, full: 0.05, max: 0.005, when: "stylus_jitter < 0.02"}

  force_sensing:
    critical: true          # a robot must not trust a human it can no longer feel
    penalties:
      # the force sensor has not changed for more than health.stale_after (2 s): frozen or
      # stuck, the robot is blind to the operator; fully penalised 0.5 s later (φ empties in
      # about half a second, so the robot takes over before it acts on a dead reading)
      - {observe: contact_age, shape: linear, zero: 2.0, full: 2.5, max: 0.25}
    rewards:
      # a live sensor changes at every sample; confidence in it returns over 10 s
      - {observe: contact_age, shape: linear, zero: 1.0, full: 0.5, max: 0.01}

confidence:
  # 0 (0.2 had 0.3): with C_min 0.3 a non-critical component at its floor could not bring C
  # below c_thresh, so stalls and erratic input never caused a take-over. Re-tuned in 0.3 on
  # simulated operators (seeds 1-10) with the non-critical penalties at up to 0.05 a step;
  # validated on seeds 21-40 in docs/validation/teleop.md.
  c_min: 0.0

health:
  stale_after: 2.0  # s: a signal unchanged for longer is reported in /confidence/health
  penalize: critical  # a dead sensor of a critical component costs its confidence (docs/method.md §4.1)
  penalty: 0.1       # per step while stale: the robot takes over within about a second

roles:
  risk: moderate
