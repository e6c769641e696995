# pgsim sweep examples/sweep_random.yaml --out sweeps/random --format npz
# Six random cases (zip of random draws): healthy or pitted, pit size and depth, speed and sensor noise.
base:
  preset: paper
  set:
    sensors.housing_angles_deg: [0.0, 90.0]
duration: 1.0
settle: 0.5            # s simulated first and dropped (the start-up transient lasts about 0.3 s)
seed: 2024
combine: zip
axes:
  fault.type: {dist: choice, values: [none, pit], count: 6}
  fault.r: {dist: uniform, low: 0.05, high: 0.2, count: 6}
  fault.delta: {dist: uniform, low: 0.16, high: 0.64, count: 6}
  operating.sun_speed_rpm: {dist: choice, values: [600, 800, 900, 1000, 1200], count: 6}
  sensors.noise_density: {dist: loguniform, low: 1.0e-4, high: 1.0e-2, count: 6}
