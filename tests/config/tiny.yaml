# The default study in miniature, for the end-to-end test and CI: one road class, each
# study's structure kept (m, k, c at two variations; two speeds; two SNRs), 2 samples per
# cell, 30 m roads. Only sizes differ from config/config.yaml; every key is explained in
# config/README.md.
seed: 2024
n_samples: 2
shard_size: 2
dt: 0.001
road_length_m: 30
margin_m: 10
dx_m: 0.05
taper_m: 5
road_method: spectral
distribution: uniform
sensors: [a1, a2, deflection]
nominal_car: {m1: 372, m2: 59, k1: 36540, k2: 242000, c1: 3300}
estimators: [wiener, kalman, ica_oracle, adaptive]
headline_metric: relative_error
band_cycles_per_m: [0.05, 1.0]
figure_cell: {param: mkc, var_pct: 60, speed_kmh: 54, snr_db: 9.5}
studies:
  uncertainty: {road_classes: [C], parameters: [m, k, c], variations_pct: [20, 60], speeds_kmh: [54], snr_db: [inf]}
  speed:       {road_classes: [C], parameters: [mkc], variations_pct: [60], speeds_kmh: [50, 100], snr_db: [inf]}
  noise:       {road_classes: [C], parameters: [mkc], variations_pct: [60], speeds_kmh: [54], snr_db: [3.5, 9.5]}
  realism:     {road_classes: [C], parameters: [mkc], variations_pct: [60], speeds_kmh: [54], snr_db: [9.5],
                conditions: [paper, iso_w3, events, damper_1to3, logger_100hz, phone_dashboard],
                extra_estimators: {calibrated: [paper, phone_dashboard]}}
conditions:
  iso_w3:       {road: {waviness: 3.0}}
  events:       {description: "a pothole and a hump", road: {events: [{kind: pothole, at_m: 20, length_m: 0.6, depth_m: 0.03}, {kind: hump, at_m: 32, length_m: 3.7, height_m: 0.05}]}}
  damper_1to3:  {car: {damper_ratio: 3}}
  logger_100hz: {recorder: {rate_hz: 100}}
  phone_dashboard: {car: {model: halfcar, preset: sedan, x_phone: 0.9, holder_hz: 12, holder_zeta: 0.1}}
