# pgsim sweep examples/sweep_grid.yaml --out sweeps/grid
# A 2 x 2 x 2 grid on the paper preset: pit size x roughness set x input speed, 8 labelled recordings.
# Speeds keep an integer number of samples per planet revolution (12 800 Hz over the planet rate
# rpm/60 x 18/27 x 72/90: 1 440 000 / rpm), so every case runs on the fast transition tables.
base:
  preset: paper
duration: 1.0          # s recorded per case
settle: 0.5            # s simulated first and dropped (the start-up transient lasts about 0.3 s)
seed: 1
combine: product
axes:
  fault.r: [0.05, 0.2]
  roughness.preset: [A, D]
  operating.sun_speed_rpm: {from: 800, to: 1200, num: 2}
