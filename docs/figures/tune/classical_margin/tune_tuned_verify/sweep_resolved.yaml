sweep: tune_tuned_verify
sweep_file: /work/wt-tune3/docs/figures/tune/classical_margin/tune_tuned_verify.yaml
description: 'hybrid-sim tune: the tuned gains over the uncertainty box'
base:
  file: /work/wt-tune3/docs/figures/tune/classical_margin/tune_tuned.yaml
  scenario: tune_tuned
overrides: ''
factors:
- path: reference.speed_m_per_s
  values:
  - 0.03
- path: velocity_loop.time_constants_s
  values:
  - - 0.015
    - 0.015
    - 0.015
    - 0.015
    - 0.015
    - 0.015
    - 0.015
  - - 0.03
    - 0.03
    - 0.03
    - 0.03
    - 0.03
    - 0.03
    - 0.03
  - - 0.06
    - 0.06
    - 0.06
    - 0.06
    - 0.06
    - 0.06
    - 0.06
- path: environment.stiffness_N_per_m
  values:
  - 250.0
  - 499.99999999999994
  - 1000.0
  - 2000.0000000000002
  - 4000.0
code_version: 0.1.0+6322693979407e72
points_total: 15
points_listed: all
points:
- index: 0
  values:
    reference.speed_m_per_s: 0.03
    velocity_loop.time_constants_s:
    - 0.015
    - 0.015
    - 0.015
    - 0.015
    - 0.015
    - 0.015
    - 0.015
    environment.stiffness_N_per_m: 250.0
  scenario_text: '{reference: {speed_m_per_s: 0.03}, velocity_loop: !IdealVelocityLoop {time_constants_s:
    [0.015, 0.015, 0.015, 0.015, 0.015, 0.015, 0.015]}, environment: !GuidedSpring {stiffness_N_per_m:
    250.0}}'
  content_hash: 1506fb4fa9e2aaa91b251ebfd15f82e08aa546928c4442824283f113e8c79749
- index: 1
  values:
    reference.speed_m_per_s: 0.03
    velocity_loop.time_constants_s:
    - 0.015
    - 0.015
    - 0.015
    - 0.015
    - 0.015
    - 0.015
    - 0.015
    environment.stiffness_N_per_m: 499.99999999999994
  scenario_text: '{reference: {speed_m_per_s: 0.03}, velocity_loop: !IdealVelocityLoop {time_constants_s:
    [0.015, 0.015, 0.015, 0.015, 0.015, 0.015, 0.015]}, environment: !GuidedSpring {stiffness_N_per_m:
    499.99999999999994}}'
  content_hash: 92ea4f5bdf886a756f05a8f59faa83ee619f37bf8996a2e30a542d60b544e844
- index: 2
  values:
    reference.speed_m_per_s: 0.03
    velocity_loop.time_constants_s:
    - 0.015
    - 0.015
    - 0.015
    - 0.015
    - 0.015
    - 0.015
    - 0.015
    environment.stiffness_N_per_m: 1000.0
  scenario_text: '{reference: {speed_m_per_s: 0.03}, velocity_loop: !IdealVelocityLoop {time_constants_s:
    [0.015, 0.015, 0.015, 0.015, 0.015, 0.015, 0.015]}, environment: !GuidedSpring {stiffness_N_per_m:
    1000.0}}'
  content_hash: f7e532e0d977bf4d62029fbe1fdba3354b4c1f3e80c89adadb42110ea61eae43
- index: 3
  values:
    reference.speed_m_per_s: 0.03
    velocity_loop.time_constants_s:
    - 0.015
    - 0.015
    - 0.015
    - 0.015
    - 0.015
    - 0.015
    - 0.015
    environment.stiffness_N_per_m: 2000.0000000000002
  scenario_text: '{reference: {speed_m_per_s: 0.03}, velocity_loop: !IdealVelocityLoop {time_constants_s:
    [0.015, 0.015, 0.015, 0.015, 0.015, 0.015, 0.015]}, environment: !GuidedSpring {stiffness_N_per_m:
    2000.0000000000002}}'
  content_hash: 885cdb26f7769384ad4db0c4c40f54ec6e5b4746a17cb7cc6e20b143a587ec4d
- index: 4
  values:
    reference.speed_m_per_s: 0.03
    velocity_loop.time_constants_s:
    - 0.015
    - 0.015
    - 0.015
    - 0.015
    - 0.015
    - 0.015
    - 0.015
    environment.stiffness_N_per_m: 4000.0
  scenario_text: '{reference: {speed_m_per_s: 0.03}, velocity_loop: !IdealVelocityLoop {time_constants_s:
    [0.015, 0.015, 0.015, 0.015, 0.015, 0.015, 0.015]}, environment: !GuidedSpring {stiffness_N_per_m:
    4000.0}}'
  content_hash: 52db03a253b58e8925ed18c7d96ea5342305f653e937540093a2eb0c06510068
- index: 5
  values:
    reference.speed_m_per_s: 0.03
    velocity_loop.time_constants_s:
    - 0.03
    - 0.03
    - 0.03
    - 0.03
    - 0.03
    - 0.03
    - 0.03
    environment.stiffness_N_per_m: 250.0
  scenario_text: '{reference: {speed_m_per_s: 0.03}, velocity_loop: !IdealVelocityLoop {time_constants_s:
    [0.03, 0.03, 0.03, 0.03, 0.03, 0.03, 0.03]}, environment: !GuidedSpring {stiffness_N_per_m: 250.0}}'
  content_hash: 7e3f847fc61212d11a3304fb1d523dabd8feea1ec4b10ab802de35584d5020e1
- index: 6
  values:
    reference.speed_m_per_s: 0.03
    velocity_loop.time_constants_s:
    - 0.03
    - 0.03
    - 0.03
    - 0.03
    - 0.03
    - 0.03
    - 0.03
    environment.stiffness_N_per_m: 499.99999999999994
  scenario_text: '{reference: {speed_m_per_s: 0.03}, velocity_loop: !IdealVelocityLoop {time_constants_s:
    [0.03, 0.03, 0.03, 0.03, 0.03, 0.03, 0.03]}, environment: !GuidedSpring {stiffness_N_per_m: 499.99999999999994}}'
  content_hash: 171d2780936ae7ca670f164e8cc578cf0014b506680f214416b8ee1225d341ca
- index: 7
  values:
    reference.speed_m_per_s: 0.03
    velocity_loop.time_constants_s:
    - 0.03
    - 0.03
    - 0.03
    - 0.03
    - 0.03
    - 0.03
    - 0.03
    environment.stiffness_N_per_m: 1000.0
  scenario_text: '{reference: {speed_m_per_s: 0.03}, velocity_loop: !IdealVelocityLoop {time_constants_s:
    [0.03, 0.03, 0.03, 0.03, 0.03, 0.03, 0.03]}, environment: !GuidedSpring {stiffness_N_per_m: 1000.0}}'
  content_hash: 60e14777c9d435a9a585f51e031e503b3229d09b38864776e55f0a8a688d5321
- index: 8
  values:
    reference.speed_m_per_s: 0.03
    velocity_loop.time_constants_s:
    - 0.03
    - 0.03
    - 0.03
    - 0.03
    - 0.03
    - 0.03
    - 0.03
    environment.stiffness_N_per_m: 2000.0000000000002
  scenario_text: '{reference: {speed_m_per_s: 0.03}, velocity_loop: !IdealVelocityLoop {time_constants_s:
    [0.03, 0.03, 0.03, 0.03, 0.03, 0.03, 0.03]}, environment: !GuidedSpring {stiffness_N_per_m: 2000.0000000000002}}'
  content_hash: 7f6937754f71a7a34ac6119feabdcc9da61a884fb491e96ff7913f05061624f7
- index: 9
  values:
    reference.speed_m_per_s: 0.03
    velocity_loop.time_constants_s:
    - 0.03
    - 0.03
    - 0.03
    - 0.03
    - 0.03
    - 0.03
    - 0.03
    environment.stiffness_N_per_m: 4000.0
  scenario_text: '{reference: {speed_m_per_s: 0.03}, velocity_loop: !IdealVelocityLoop {time_constants_s:
    [0.03, 0.03, 0.03, 0.03, 0.03, 0.03, 0.03]}, environment: !GuidedSpring {stiffness_N_per_m: 4000.0}}'
  content_hash: 78e6fc12a065662898b7afeab8185d36b1af0b41cb30447b4db0e7da419e00bc
- index: 10
  values:
    reference.speed_m_per_s: 0.03
    velocity_loop.time_constants_s:
    - 0.06
    - 0.06
    - 0.06
    - 0.06
    - 0.06
    - 0.06
    - 0.06
    environment.stiffness_N_per_m: 250.0
  scenario_text: '{reference: {speed_m_per_s: 0.03}, velocity_loop: !IdealVelocityLoop {time_constants_s:
    [0.06, 0.06, 0.06, 0.06, 0.06, 0.06, 0.06]}, environment: !GuidedSpring {stiffness_N_per_m: 250.0}}'
  content_hash: 3a4622b08f02e15312bc356c3f999443734e96f4a2bdf36fbaf9041defb3b0fe
- index: 11
  values:
    reference.speed_m_per_s: 0.03
    velocity_loop.time_constants_s:
    - 0.06
    - 0.06
    - 0.06
    - 0.06
    - 0.06
    - 0.06
    - 0.06
    environment.stiffness_N_per_m: 499.99999999999994
  scenario_text: '{reference: {speed_m_per_s: 0.03}, velocity_loop: !IdealVelocityLoop {time_constants_s:
    [0.06, 0.06, 0.06, 0.06, 0.06, 0.06, 0.06]}, environment: !GuidedSpring {stiffness_N_per_m: 499.99999999999994}}'
  content_hash: 9c7b3713486b493f380d993f5f9dc212f308979dbce477bacb9d27c354203871
- index: 12
  values:
    reference.speed_m_per_s: 0.03
    velocity_loop.time_constants_s:
    - 0.06
    - 0.06
    - 0.06
    - 0.06
    - 0.06
    - 0.06
    - 0.06
    environment.stiffness_N_per_m: 1000.0
  scenario_text: '{reference: {speed_m_per_s: 0.03}, velocity_loop: !IdealVelocityLoop {time_constants_s:
    [0.06, 0.06, 0.06, 0.06, 0.06, 0.06, 0.06]}, environment: !GuidedSpring {stiffness_N_per_m: 1000.0}}'
  content_hash: 31b6aaa42b3956e39c1907f4fd52e5468555ce36b324579b3643375b7a004800
- index: 13
  values:
    reference.speed_m_per_s: 0.03
    velocity_loop.time_constants_s:
    - 0.06
    - 0.06
    - 0.06
    - 0.06
    - 0.06
    - 0.06
    - 0.06
    environment.stiffness_N_per_m: 2000.0000000000002
  scenario_text: '{reference: {speed_m_per_s: 0.03}, velocity_loop: !IdealVelocityLoop {time_constants_s:
    [0.06, 0.06, 0.06, 0.06, 0.06, 0.06, 0.06]}, environment: !GuidedSpring {stiffness_N_per_m: 2000.0000000000002}}'
  content_hash: 21bd69d0ca9e0c207035e6a16138d8455fec36785633cceab4fd7707d1d8045b
- index: 14
  values:
    reference.speed_m_per_s: 0.03
    velocity_loop.time_constants_s:
    - 0.06
    - 0.06
    - 0.06
    - 0.06
    - 0.06
    - 0.06
    - 0.06
    environment.stiffness_N_per_m: 4000.0
  scenario_text: '{reference: {speed_m_per_s: 0.03}, velocity_loop: !IdealVelocityLoop {time_constants_s:
    [0.06, 0.06, 0.06, 0.06, 0.06, 0.06, 0.06]}, environment: !GuidedSpring {stiffness_N_per_m: 4000.0}}'
  content_hash: dbb2f2ce71e534f60dc5a03e7d8c84cca5b6757f746652a947515b75467197dd
