$schema: "https://json-schema.org/draft/2020-12/schema"
title: roadest study configuration
description: "the keys of config/config.yaml (see config/README.md)"
type: object
additionalProperties: false
required:
  - seed
  - n_samples
  - shard_size
  - dt
  - road_length_m
  - margin_m
  - dx_m
  - taper_m
  - road_method
  - distribution
  - sensors
  - nominal_car
  - estimators
  - headline_metric
  - band_cycles_per_m
  - figure_cell
  - studies
$defs:
  positive:
    description: "a number > 0"
    type: number
    exclusiveMinimum: 0
  snr:
    description: "a number of dB, or inf for a clean signal"
    oneOf:
      - type: number
      - type: string
        enum: ["inf", "+inf", ".inf"]
  study:
    type: object
    additionalProperties: false
    required: [road_classes, parameters, variations_pct, speeds_kmh, snr_db]
    properties:
      road_classes:
        description: "a non-empty list of distinct ISO 8608 classes A to H"
        type: array
        minItems: 1
        uniqueItems: true
        items:
          description: "an ISO 8608 class, one of A, B, C, D, E, F, G, H"
          enum: [A, B, C, D, E, F, G, H]
      parameters:
        description: "a non-empty list of distinct parameter sets from m, k, c, mkc"
        type: array
        minItems: 1
        uniqueItems: true
        items:
          description: "one of m (sprung mass), k (stiffness), c (damping), mkc (all three)"
          enum: [m, k, c, mkc]
      variations_pct:
        description: "a non-empty list of distinct variations in [0, 100) percent"
        type: array
        minItems: 1
        uniqueItems: true
        items:
          description: "a variation in percent, 0 <= p < 100"
          type: number
          minimum: 0
          exclusiveMaximum: 100
      speeds_kmh:
        description: "a non-empty list of distinct speeds > 0 km/h"
        type: array
        minItems: 1
        uniqueItems: true
        items:
          description: "a speed in km/h, > 0"
          type: number
          exclusiveMinimum: 0
      snr_db:
        description: "a non-empty list of distinct SNR values in dB (a number, or inf)"
        type: array
        minItems: 1
        uniqueItems: true
        items:
          $ref: "#/$defs/snr"
      extra_estimators:
        description: "estimators scored in this study's cells besides estimators: a mapping of an estimator to the list of this study's conditions whose cells run it"
        type: object
        additionalProperties:
          description: "a non-empty list of distinct conditions of this study"
          type: array
          minItems: 1
          uniqueItems: true
          items:
            type: string
      conditions:
        description: "a non-empty list of distinct condition names: paper, or keys of conditions"
        type: array
        minItems: 1
        uniqueItems: true
        items:
          description: "paper, or the name of a condition defined under conditions"
          type: string
  nonnegative:
    description: "a number >= 0"
    type: number
    minimum: 0
  event:
    description: "a road event: kind (pothole, hump, joint), at_m and its shape's fields (roadest.features)"
    type: object
    required: [kind]
    properties:
      kind:
        description: "one of pothole, hump, joint"
        enum: [pothole, hump, joint]
  sensor_values:
    description: "a mapping of sensors (a1, a2, deflection) to numbers in the sensor's unit"
    type: object
    additionalProperties: false
    properties:
      a1: {type: number, description: "m/s^2"}
      a2: {type: number, description: "m/s^2"}
      deflection: {type: number, description: "m"}
  condition:
    description: "a realism condition: any of road, car, recorder, and a description"
    type: object
    additionalProperties: false
    properties:
      description:
        description: "a short text for the tables and figures"
        type: string
      road:
        description: "the road: waviness, events, event_rates, envelope_m, or a measured profile"
        type: object
        additionalProperties: false
        minProperties: 1
        properties:
          waviness:
            description: "the ISO 8608 waviness w, 1 <= w <= 4 (2: the paper's road)"
            type: number
            minimum: 1
            maximum: 4
          events:
            description: "a list of events at given positions (kind, at_m, ...)"
            type: array
            items:
              $ref: "#/$defs/event"
          event_rates:
            description: "a list of event templates, each with rate_per_km (> 0) drawn at random positions"
            type: array
            items:
              allOf:
                - $ref: "#/$defs/event"
                - type: object
                  required: [rate_per_km]
                  properties:
                    rate_per_km:
                      description: "events per km, > 0"
                      type: number
                      exclusiveMinimum: 0
          envelope_m:
            description: "the tyre's contact length over the events in m, >= 0 (0.25: the 250 mm moving average)"
            type: number
            minimum: 0
          profile:
            description: "the path of a measured profile file (CSV distance_m, elevation_m, or ERD)"
            type: string
            minLength: 1
          profile_scale:
            description: "one of class (scale the profile to the cell's road class), none (its own elevations)"
            enum: [class, none]
      car:
        description: "the real car's departures: c2, damper_ratio, k3, bump_stop_m, k_bump, lift_off; or a half-car: model halfcar, preset, and HalfCar fields (roadest.halfcar)"
        type: object
        additionalProperties: false
        minProperties: 1
        properties:
          model:
            description: "halfcar (roadest.halfcar: pitch plane, a phone on a holder; records a1 only)"
            enum: [halfcar]
          preset:
            description: "the half-car the fields override: sedan"
            enum: [sedan]
          m_body:
            $ref: "#/$defs/positive"
            description: "the half-car's m_body in kg, > 0"
          i_pitch:
            $ref: "#/$defs/positive"
            description: "the half-car's i_pitch in kg m^2, > 0"
          a:
            $ref: "#/$defs/positive"
            description: "the half-car's a in m, > 0"
          b:
            $ref: "#/$defs/positive"
            description: "the half-car's b in m, > 0"
          k_front:
            $ref: "#/$defs/positive"
            description: "the half-car's k_front in N/m, > 0"
          c_front:
            $ref: "#/$defs/positive"
            description: "the half-car's c_front in N s/m, > 0"
          k_rear:
            $ref: "#/$defs/positive"
            description: "the half-car's k_rear in N/m, > 0"
          c_rear:
            $ref: "#/$defs/positive"
            description: "the half-car's c_rear in N s/m, > 0"
          k_tyre_front:
            $ref: "#/$defs/positive"
            description: "the half-car's k_tyre_front in N/m, > 0"
          k_tyre_rear:
            $ref: "#/$defs/positive"
            description: "the half-car's k_tyre_rear in N/m, > 0"
          m_wheel_front:
            $ref: "#/$defs/positive"
            description: "the half-car's m_wheel_front in kg, > 0"
          m_wheel_rear:
            $ref: "#/$defs/positive"
            description: "the half-car's m_wheel_rear in kg, > 0"
          c_tyre_front:
            $ref: "#/$defs/nonnegative"
            description: "the half-car's c_tyre_front in N s/m, >= 0"
          c_tyre_rear:
            $ref: "#/$defs/nonnegative"
            description: "the half-car's c_tyre_rear in N s/m, >= 0"
          x_phone:
            description: "the phone's position from the centre of gravity in m, positive forward (within 1 m beyond either axle)"
            type: number
          holder_hz:
            description: "the holder's natural frequency in Hz, 0.5 to 200, or null (a rigid mount)"
            type: [number, "null"]
          holder_zeta:
            $ref: "#/$defs/positive"
            description: "the holder's damping ratio, in (0, 2]"
          c2:
            $ref: "#/$defs/nonnegative"
            description: "the tyre damping in N s/m, >= 0"
          damper_ratio:
            $ref: "#/$defs/positive"
            description: "rebound over compression damping, > 0 (1: a symmetric damper)"
          k3:
            $ref: "#/$defs/nonnegative"
            description: "the cubic spring term in N/m^3, >= 0"
          bump_stop_m:
            $ref: "#/$defs/positive"
            description: "the bump-stop clearance in m, > 0"
          k_bump:
            $ref: "#/$defs/nonnegative"
            description: "the bump-stop stiffness in N/m, >= 0"
          lift_off:
            description: "true or false: the tyre may leave the road"
            type: boolean
      recorder:
        description: "the logger: rate_hz, antialias_order, antialias_cutoff, phase, bias, quantum"
        type: object
        additionalProperties: false
        minProperties: 1
        properties:
          rate_hz:
            $ref: "#/$defs/positive"
            description: "the logger's sample rate in Hz, > 0"
          antialias_order:
            description: "the anti-alias Butterworth order, an integer 1 to 10"
            type: integer
            minimum: 1
            maximum: 10
          antialias_cutoff:
            description: "the anti-alias cut-off as a fraction of rate_hz, 0 < cutoff <= 0.5"
            type: number
            exclusiveMinimum: 0
            maximum: 0.5
          phase:
            description: "one of zero, causal"
            enum: [zero, causal]
          bias:
            $ref: "#/$defs/sensor_values"
          quantum:
            $ref: "#/$defs/sensor_values"
properties:
  seed:
    description: "an integer >= 0"
    type: integer
    minimum: 0
  n_samples:
    description: "an integer >= 1 (Monte Carlo samples per cell)"
    type: integer
    minimum: 1
  shard_size:
    description: "an integer >= 1 (samples per artifact)"
    type: integer
    minimum: 1
  dt:
    description: "a time step in s, > 0 (and below a tenth of the wheel-hop period)"
    type: number
    exclusiveMinimum: 0
  road_length_m:
    description: "the evaluated road length in m, >= 20"
    type: number
    minimum: 20
  margin_m:
    description: "the margin dropped at each end in m, >= 0"
    type: number
    minimum: 0
  dx_m:
    description: "the spatial road spacing in m, 0 < dx_m <= 0.1766 (resolves 2.83 cycles/m)"
    type: number
    exclusiveMinimum: 0
    maximum: 0.1766
  taper_m:
    description: "the taper length at the start of the road in m, >= 0"
    type: number
    minimum: 0
  road_method:
    description: "one of spectral, white_noise"
    enum: [spectral, white_noise]
  distribution:
    description: "one of uniform, normal"
    enum: [uniform, normal]
  sensors:
    description: "a non-empty list of distinct sensors from a1, a2, deflection"
    type: array
    minItems: 1
    uniqueItems: true
    items:
      description: "one of a1, a2, deflection"
      enum: [a1, a2, deflection]
  nominal_car:
    description: "m1, m2 (kg), k1, k2 (N/m), c1 (N s/m), each > 0"
    type: object
    additionalProperties: false
    required: [m1, m2, k1, k2, c1]
    properties:
      m1:
        $ref: "#/$defs/positive"
        description: "the sprung mass in kg, > 0"
      m2:
        $ref: "#/$defs/positive"
        description: "the unsprung mass in kg, > 0"
      k1:
        $ref: "#/$defs/positive"
        description: "the suspension stiffness in N/m, > 0"
      k2:
        $ref: "#/$defs/positive"
        description: "the tyre stiffness in N/m, > 0"
      c1:
        $ref: "#/$defs/positive"
        description: "the suspension damping in N s/m, > 0"
  estimators:
    description: "a non-empty list of distinct registered estimator names"
    type: array
    minItems: 1
    uniqueItems: true
    items:
      description: "a registered estimator name"
      type: string
  headline_metric:
    description: "one of relative_error, rms_error, gd_error, correlation"
    enum: [relative_error, rms_error, gd_error, correlation]
  band_cycles_per_m:
    description: "[low, high] in cycles/m, 0.011 <= low < high <= 2.83"
    type: array
    minItems: 2
    maxItems: 2
    items:
      description: "a spatial frequency in cycles/m, > 0"
      type: number
      exclusiveMinimum: 0
  figure_cell:
    description: "the cell whose first samples the figures show: param, var_pct, speed_kmh, snr_db"
    type: object
    additionalProperties: false
    required: [param, var_pct, speed_kmh, snr_db]
    properties:
      param:
        description: "one of m, k, c, mkc"
        enum: [m, k, c, mkc]
      var_pct:
        description: "a variation in percent, 0 <= p < 100"
        type: number
        minimum: 0
        exclusiveMaximum: 100
      speed_kmh:
        $ref: "#/$defs/positive"
        description: "a speed in km/h, > 0"
      snr_db:
        $ref: "#/$defs/snr"
  studies:
    description: "the studies uncertainty, speed, noise, realism (at least one)"
    type: object
    additionalProperties: false
    minProperties: 1
    properties:
      uncertainty:
        $ref: "#/$defs/study"
      speed:
        $ref: "#/$defs/study"
      noise:
        $ref: "#/$defs/study"
      realism:
        $ref: "#/$defs/study"
  conditions:
    description: "named realism conditions (a name of letters, digits, _ . + -), each a road, car or recorder departure"
    type: object
    propertyNames:
      description: "a condition name: letters, digits, _ . + - (not paper)"
      pattern: "^[A-Za-z0-9][A-Za-z0-9_.+-]*$"
    additionalProperties:
      $ref: "#/$defs/condition"
