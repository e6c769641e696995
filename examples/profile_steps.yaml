# Speed steps (each speed held from its time on) with a load step at 1.5 s and a torque ramp from 3 s to 4 s.
# pgsim simulate --profile examples/profile_steps.yaml --settle 0.5 --npz out/steps.npz
# Each new torque rebuilds the load-dependent TVMS tables (about 0.07 s): the ramp runs as 0.25 s steps.
duration_s: 4.5
speed_rpm:
  steps: [[0.0, 600], [1.0, 800], [2.0, 1000], [3.0, 800]]
torque_Nm:
  ramps: [[0.0, 20], [1.5, 20], [1.5, 30], [3.0, 30], [4.0, 15]]
load_step_s: 0.25
