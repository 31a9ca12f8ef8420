# The six disturbances of the paper's Fig. 6, in its order. gym.make(..., disturbances="this.yaml").
# Each: type (table_lift | table_shake | human_stop), phase + delay (s, from the phase's start: a stroke starts at
# touch-down) or at (s), parameters, *_range for randomisation.
disturbances:
- type: table_lift
  phase: 0
  delay: 0.3
  at: null
  name: 1_slow_lift
  amplitude: 0.124
  speed: 0.044
  hold: 0.0
  amplitude_range: [0.12, 0.128]
  speed_range: [0.04, 0.047]
- type: table_lift
  phase: 2
  delay: 1.0
  at: null
  name: 2_fast_lift
  amplitude: 0.13
  speed: 0.121
  hold: 0.0
  amplitude_range: [0.116, 0.144]
  speed_range: [0.116, 0.126]
- type: table_shake
  phase: 4
  delay: 0.8
  at: null
  name: 3_low_freq_shake
  amplitude: 0.087
  frequency: 0.77
  duration: 3.9
  amplitude_range: [0.076, 0.099]
  frequency_range: [0.68, 0.86]
- type: table_shake
  phase: 6
  delay: 0.8
  at: null
  name: 4_high_freq_shake
  amplitude: 0.043
  frequency: 2.12
  duration: 3.8
  amplitude_range: [0.042, 0.044]
  frequency_range: [2.0, 2.24]
- type: human_stop
  phase: 8
  delay: 2.0
  at: null
  name: 5_human_stop_stroke
  duration: 1.5
  axis: x
  stiffness: 2000.0
  damping: 80.0
  ramp: 0.1
  duration_range: [1.0, 2.0]
- type: human_stop
  phase: 9
  delay: 0.6
  at: null
  name: 6_human_stop_free
  duration: 1.0
  axis: x
  stiffness: 2000.0
  damping: 80.0
  ramp: 0.1
  duration_range: [0.8, 1.2]
