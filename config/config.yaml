# roadest: the paper's robustness study and the realism study (the default). Every key is
# explained in config/README.md and checked by scripts/roadest/data/config.schema.yaml.
seed: 2024
n_samples: 500          # Monte Carlo samples per cell (the paper: 500)
shard_size: 500         # samples per artifact (one shard per cell; see config/README.md)
dt: 0.001               # s
road_length_m: 100      # evaluated length, m; margins come on top
margin_m: 20            # m dropped at each end of the run (start-up transients, filter edges)
dx_m: 0.05              # spatial spacing of the generated roads, m
taper_m: 5              # half-cosine rise from zero over the first metres of the road
road_method: spectral   # ISO 8608 generator: spectral (sum of harmonics) or white_noise
distribution: uniform   # of the parameter variation: uniform (+-p %) or normal (p = 3 sigma)
sensors: [a1, a2, deflection]
nominal_car: {m1: 372, m2: 59, k1: 36540, k2: 242000, c1: 3300}
estimators: [ica, ica_oracle, wiener, kalman, adaptive]
headline_metric: relative_error
band_cycles_per_m: [0.05, 1.0]
figure_cell: {param: mkc, var_pct: 60, speed_kmh: 54, snr_db: 9.5}
studies:
  uncertainty: {road_classes: [A, C, E], parameters: [m, k, c], variations_pct: [20, 40, 60], speeds_kmh: [54], snr_db: [inf]}
  speed:       {road_classes: [A, C, E], parameters: [mkc], variations_pct: [60], speeds_kmh: [20, 50, 100], snr_db: [inf]}
  noise:       {road_classes: [A, C, E], parameters: [mkc], variations_pct: [60], speeds_kmh: [54], snr_db: [0.9, 3.5, 9.5]}
  realism:     {road_classes: [C], parameters: [mkc], variations_pct: [60], speeds_kmh: [54], snr_db: [9.5],
                conditions: [paper, iso_w1.5, iso_w2.5, iso_w3, events, tyre_damping, damper_1to3, logger_100hz,
                             phone_dashboard, phone_floor],
                extra_estimators: {calibrated: [paper, phone_dashboard, phone_floor]}}
# The world beyond the paper: roads, cars and loggers the estimators' model did not generate.
# "paper" (the paper's world: ISO road w = 2, the linear car of Table 1, an ideal 1 kHz
# recorder) is implicit; each condition changes its road, car or recorder (config/README.md).
conditions:
  iso_w1.5:     {description: "ISO 8608 road of waviness w = 1.5", road: {waviness: 1.5}}
  iso_w2.5:     {description: "ISO 8608 road of waviness w = 2.5", road: {waviness: 2.5}}
  iso_w3:       {description: "ISO 8608 road of waviness w = 3", road: {waviness: 3.0}}
  events:       {description: "a 3 cm pothole at 50 m and a 5 cm hump at 90 m",
                 road: {events: [{kind: pothole, at_m: 50, length_m: 0.6, depth_m: 0.03},
                                 {kind: hump, at_m: 90, length_m: 3.7, height_m: 0.05}]}}
  tyre_damping: {description: "tyre damping c2 = 300 N s/m", car: {c2: 300}}
  damper_1to3:  {description: "a damper 1:3 compression:rebound", car: {damper_ratio: 3}}
  logger_100hz: {description: "a 100 Hz logger (4th-order anti-alias filter at 40 Hz)", recorder: {rate_hz: 100}}
  phone_dashboard: {description: "a half-car (sedan), phone 0.9 m ahead of the centre of gravity on a 12 Hz holder",
                    car: {model: halfcar, preset: sedan, x_phone: 0.9, holder_hz: 12, holder_zeta: 0.1}}
  phone_floor:  {description: "a half-car (sedan), phone on the floor 0.3 m behind the centre of gravity, rigid mount",
                 car: {model: halfcar, preset: sedan, x_phone: -0.3, holder_hz: null}}
