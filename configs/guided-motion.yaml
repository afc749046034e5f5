# Human-guided robot motion (kinesthetic guidance / co-manipulation), e.g. the Panda
# Co-Manipulation Dataset: a person guides the end-effector by hand through a force/torque
# sensor to trace a path, with speed changes and pauses.
#
# Expects a log imported with `robconf import ... --stream robot` holding
#   robot/F    (T, 3) operator force at the handle, N
#   robot/vel  (T, 3) end-effector velocity, m/s
# (see docs/import_export.md: the Panda .mat at 1 kHz, --time-axis columns).
#
# The robot judges three things about its human guide:
#   operator_force  how hard the person pushes (critical: a guide who fights the robot with
#                   large forces is not in smooth control; light guidance is 1-5 N)
#   speed           how fast the person moves the end-effector (tracing a symbol by hand is
#                   calm: above 15 cm/s the motion is hasty)
#   pauses          standing still while still pressing on the handle: the person hesitates,
#                   the robot cannot tell what is wanted next
task: guided-motion
t_step: 0.1                 # s: confidence updated at 10 Hz (the log is 1 kHz)
tau: 0.02                   # largest reward or penalty in one step

observations:
  # magnitude of the operator's force, mean over each 100 ms step (smooths sensor noise)
  force: {signal: robot/F, op: norm, resample: mean}
  # seconds since the force/torque sensor's reading last changed (its health)
  force_age: {signal: robot/F, op: age}
  # end-effector speed, mean over each step
  speed: {signal: robot/vel, op: norm, resample: mean}

components:
  operator_force:
    critical: true
    initial: 1.0
    penalties:
      # above 8 N the person is fighting the robot; the full penalty at 15 N
      - {observe: force, shape: linear, zero: 8.0, full: 15.0}
    rewards:
      # light guidance (below 5 N, fully at 3 N) slowly restores confidence
      - {observe: force, shape: linear, zero: 5.0, full: 3.0, max: 0.005}

  speed:
    weight: 1.0
    penalties:
      # hasty motion: from 15 cm/s, fully at 25 cm/s
      - {observe: speed, shape: linear, zero: 0.15, full: 0.25}
    rewards:
      # calm motion, below 10 cm/s
      - {observe: speed, shape: linear, zero: 0.15, full: 0.10, max: 0.005}

  pauses:
    weight: 0.5
    penalties:
      # standing still (below 5 mm/s) while pressing on the handle (more than 1 N)
      - {observe: speed, shape: step, at: 0.005, above: false, max: 0.01, when: "force > 1.0"}
    rewards:
      # moving again (above 1 cm/s)
      - {observe: speed, shape: step, at: 0.01, max: 0.005}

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

confidence: {c_min: 0.3}    # confidence with every non-critical component at zero

health:
  stale_after: 2.0  # s: a signal unchanged for longer is reported in /confidence/health
