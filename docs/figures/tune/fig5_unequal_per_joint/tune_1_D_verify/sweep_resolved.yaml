sweep: tune_1_D_verify
sweep_file: /work/wt-fidelity/docs/figures/tune/fig5_unequal_per_joint/tune_1_D_verify.yaml
description: 'hybrid-sim tune: the tuned gains over the uncertainty box'
base:
  file: /work/wt-fidelity/docs/figures/tune/fig5_unequal_per_joint/tune_1_D.yaml
  scenario: tune_1_D
overrides: ''
factors:
- path: reference.speed_m_per_s
  values:
  - 0.03
- path: velocity_loop.time_constants_s
  values:
  - - 0.029999999999999995
    - 0.023810999999999995
    - 0.018898799999999997
    - 0.014999999999999998
    - 0.011905500000000003
    - 0.00944941
    - 0.007499999999999998
  - - 0.12000000000000002
    - 0.0952441
    - 0.07559530000000003
    - 0.06
    - 0.047622
    - 0.0377976
    - 0.029999999999999995
  - - 0.09754942947055384
    - 0.08659967628336912
    - 0.031247277672457496
    - 0.02486407604439099
    - 0.014454504411863774
    - 0.02055800672935034
    - 0.013472632062171967
  - - 0.03519099924228121
    - 0.044658140341647015
    - 0.048114291335458456
    - 0.04706439179831565
    - 0.0356679054111508
    - 0.010741030387022456
    - 0.02747723073617245
  - - 0.04934537856775651
    - 0.05121222722317112
    - 0.01903782426978142
    - 0.019460739365699094
    - 0.024073238234292308
    - 0.018168672973534986
    - 0.009939866649207235
- path: environment.stiffness_N_per_m
  values:
  - 250.0
  - 499.99999999999994
  - 1000.0
  - 2000.0000000000002
  - 4000.0
code_version: 0.1.0+3943f1846e34fdd0
points_total: 25
points_listed: all
points:
- index: 0
  values:
    reference.speed_m_per_s: 0.03
    velocity_loop.time_constants_s:
    - 0.029999999999999995
    - 0.023810999999999995
    - 0.018898799999999997
    - 0.014999999999999998
    - 0.011905500000000003
    - 0.00944941
    - 0.007499999999999998
    environment.stiffness_N_per_m: 250.0
  scenario_text: '{reference: {speed_m_per_s: 0.03}, velocity_loop: !IdealVelocityLoop {time_constants_s:
    [0.029999999999999995, 0.023810999999999995, 0.018898799999999997, 0.014999999999999998, 0.011905500000000003,
    0.00944941, 0.007499999999999998]}, environment: !GuidedSpring {stiffness_N_per_m: 250.0}}'
  content_hash: d211436a8d16239221777a1041b9ffb6fd9d4725ab9ed6c861b2276c10652593
- index: 1
  values:
    reference.speed_m_per_s: 0.03
    velocity_loop.time_constants_s:
    - 0.029999999999999995
    - 0.023810999999999995
    - 0.018898799999999997
    - 0.014999999999999998
    - 0.011905500000000003
    - 0.00944941
    - 0.007499999999999998
    environment.stiffness_N_per_m: 499.99999999999994
  scenario_text: '{reference: {speed_m_per_s: 0.03}, velocity_loop: !IdealVelocityLoop {time_constants_s:
    [0.029999999999999995, 0.023810999999999995, 0.018898799999999997, 0.014999999999999998, 0.011905500000000003,
    0.00944941, 0.007499999999999998]}, environment: !GuidedSpring {stiffness_N_per_m: 499.99999999999994}}'
  content_hash: fadaab119ba23b616009ed1f61776347811a408d887ad8b45e76c2e4eee53e7a
- index: 2
  values:
    reference.speed_m_per_s: 0.03
    velocity_loop.time_constants_s:
    - 0.029999999999999995
    - 0.023810999999999995
    - 0.018898799999999997
    - 0.014999999999999998
    - 0.011905500000000003
    - 0.00944941
    - 0.007499999999999998
    environment.stiffness_N_per_m: 1000.0
  scenario_text: '{reference: {speed_m_per_s: 0.03}, velocity_loop: !IdealVelocityLoop {time_constants_s:
    [0.029999999999999995, 0.023810999999999995, 0.018898799999999997, 0.014999999999999998, 0.011905500000000003,
    0.00944941, 0.007499999999999998]}, environment: !GuidedSpring {stiffness_N_per_m: 1000.0}}'
  content_hash: 80d93635c97088c8203962e4437dcdec28261954e8b88394e228ed9f87da0b8e
- index: 3
  values:
    reference.speed_m_per_s: 0.03
    velocity_loop.time_constants_s:
    - 0.029999999999999995
    - 0.023810999999999995
    - 0.018898799999999997
    - 0.014999999999999998
    - 0.011905500000000003
    - 0.00944941
    - 0.007499999999999998
    environment.stiffness_N_per_m: 2000.0000000000002
  scenario_text: '{reference: {speed_m_per_s: 0.03}, velocity_loop: !IdealVelocityLoop {time_constants_s:
    [0.029999999999999995, 0.023810999999999995, 0.018898799999999997, 0.014999999999999998, 0.011905500000000003,
    0.00944941, 0.007499999999999998]}, environment: !GuidedSpring {stiffness_N_per_m: 2000.0000000000002}}'
  content_hash: fb6bfb0f55e52472eb8baa83ad007608a20f4036151147f7acba48dadb3e7d5b
- index: 4
  values:
    reference.speed_m_per_s: 0.03
    velocity_loop.time_constants_s:
    - 0.029999999999999995
    - 0.023810999999999995
    - 0.018898799999999997
    - 0.014999999999999998
    - 0.011905500000000003
    - 0.00944941
    - 0.007499999999999998
    environment.stiffness_N_per_m: 4000.0
  scenario_text: '{reference: {speed_m_per_s: 0.03}, velocity_loop: !IdealVelocityLoop {time_constants_s:
    [0.029999999999999995, 0.023810999999999995, 0.018898799999999997, 0.014999999999999998, 0.011905500000000003,
    0.00944941, 0.007499999999999998]}, environment: !GuidedSpring {stiffness_N_per_m: 4000.0}}'
  content_hash: 07e53ab7bc237f2e13d3ae9c973ce8425902c4110baee264c458e4ddc6903456
- index: 5
  values:
    reference.speed_m_per_s: 0.03
    velocity_loop.time_constants_s:
    - 0.12000000000000002
    - 0.0952441
    - 0.07559530000000003
    - 0.06
    - 0.047622
    - 0.0377976
    - 0.029999999999999995
    environment.stiffness_N_per_m: 250.0
  scenario_text: '{reference: {speed_m_per_s: 0.03}, velocity_loop: !IdealVelocityLoop {time_constants_s:
    [0.12000000000000002, 0.0952441, 0.07559530000000003, 0.06, 0.047622, 0.0377976, 0.029999999999999995]},
    environment: !GuidedSpring {stiffness_N_per_m: 250.0}}'
  content_hash: 5532c374abb280feff6459b110104942f697021eaf793440a11d34fb36db2f8c
- index: 6
  values:
    reference.speed_m_per_s: 0.03
    velocity_loop.time_constants_s:
    - 0.12000000000000002
    - 0.0952441
    - 0.07559530000000003
    - 0.06
    - 0.047622
    - 0.0377976
    - 0.029999999999999995
    environment.stiffness_N_per_m: 499.99999999999994
  scenario_text: '{reference: {speed_m_per_s: 0.03}, velocity_loop: !IdealVelocityLoop {time_constants_s:
    [0.12000000000000002, 0.0952441, 0.07559530000000003, 0.06, 0.047622, 0.0377976, 0.029999999999999995]},
    environment: !GuidedSpring {stiffness_N_per_m: 499.99999999999994}}'
  content_hash: 320bc83919a8f2dc7648e31b2e8614e4776b74f8b0f2cb073e1f8c009874fe95
- index: 7
  values:
    reference.speed_m_per_s: 0.03
    velocity_loop.time_constants_s:
    - 0.12000000000000002
    - 0.0952441
    - 0.07559530000000003
    - 0.06
    - 0.047622
    - 0.0377976
    - 0.029999999999999995
    environment.stiffness_N_per_m: 1000.0
  scenario_text: '{reference: {speed_m_per_s: 0.03}, velocity_loop: !IdealVelocityLoop {time_constants_s:
    [0.12000000000000002, 0.0952441, 0.07559530000000003, 0.06, 0.047622, 0.0377976, 0.029999999999999995]},
    environment: !GuidedSpring {stiffness_N_per_m: 1000.0}}'
  content_hash: e39462f997232486f8eb4270bf2995583f7f84360da93936d2c720daa73ed224
- index: 8
  values:
    reference.speed_m_per_s: 0.03
    velocity_loop.time_constants_s:
    - 0.12000000000000002
    - 0.0952441
    - 0.07559530000000003
    - 0.06
    - 0.047622
    - 0.0377976
    - 0.029999999999999995
    environment.stiffness_N_per_m: 2000.0000000000002
  scenario_text: '{reference: {speed_m_per_s: 0.03}, velocity_loop: !IdealVelocityLoop {time_constants_s:
    [0.12000000000000002, 0.0952441, 0.07559530000000003, 0.06, 0.047622, 0.0377976, 0.029999999999999995]},
    environment: !GuidedSpring {stiffness_N_per_m: 2000.0000000000002}}'
  content_hash: fa01e927eaddd887cd92d13ba78bdbb55522ee975ae7fdecc6453d2e19f94d2c
- index: 9
  values:
    reference.speed_m_per_s: 0.03
    velocity_loop.time_constants_s:
    - 0.12000000000000002
    - 0.0952441
    - 0.07559530000000003
    - 0.06
    - 0.047622
    - 0.0377976
    - 0.029999999999999995
    environment.stiffness_N_per_m: 4000.0
  scenario_text: '{reference: {speed_m_per_s: 0.03}, velocity_loop: !IdealVelocityLoop {time_constants_s:
    [0.12000000000000002, 0.0952441, 0.07559530000000003, 0.06, 0.047622, 0.0377976, 0.029999999999999995]},
    environment: !GuidedSpring {stiffness_N_per_m: 4000.0}}'
  content_hash: fb6b2ef792891cd0943e71911852b12b61fec7e8589ff4c83dbcf63c08430f72
- index: 10
  values:
    reference.speed_m_per_s: 0.03
    velocity_loop.time_constants_s:
    - 0.09754942947055384
    - 0.08659967628336912
    - 0.031247277672457496
    - 0.02486407604439099
    - 0.014454504411863774
    - 0.02055800672935034
    - 0.013472632062171967
    environment.stiffness_N_per_m: 250.0
  scenario_text: '{reference: {speed_m_per_s: 0.03}, velocity_loop: !IdealVelocityLoop {time_constants_s:
    [0.09754942947055384, 0.08659967628336912, 0.031247277672457496, 0.02486407604439099, 0.014454504411863774,
    0.02055800672935034, 0.013472632062171967]}, environment: !GuidedSpring {stiffness_N_per_m: 250.0}}'
  content_hash: be5a20eb2642bfa13449e0852a8ad94d760f31c2b028919eaa7bb97fccb7285e
- index: 11
  values:
    reference.speed_m_per_s: 0.03
    velocity_loop.time_constants_s:
    - 0.09754942947055384
    - 0.08659967628336912
    - 0.031247277672457496
    - 0.02486407604439099
    - 0.014454504411863774
    - 0.02055800672935034
    - 0.013472632062171967
    environment.stiffness_N_per_m: 499.99999999999994
  scenario_text: '{reference: {speed_m_per_s: 0.03}, velocity_loop: !IdealVelocityLoop {time_constants_s:
    [0.09754942947055384, 0.08659967628336912, 0.031247277672457496, 0.02486407604439099, 0.014454504411863774,
    0.02055800672935034, 0.013472632062171967]}, environment: !GuidedSpring {stiffness_N_per_m: 499.99999999999994}}'
  content_hash: 0eea7e67ee60f2d1d4ae436cb2061ba12760bc5609ecb5174d29a7e1496525ba
- index: 12
  values:
    reference.speed_m_per_s: 0.03
    velocity_loop.time_constants_s:
    - 0.09754942947055384
    - 0.08659967628336912
    - 0.031247277672457496
    - 0.02486407604439099
    - 0.014454504411863774
    - 0.02055800672935034
    - 0.013472632062171967
    environment.stiffness_N_per_m: 1000.0
  scenario_text: '{reference: {speed_m_per_s: 0.03}, velocity_loop: !IdealVelocityLoop {time_constants_s:
    [0.09754942947055384, 0.08659967628336912, 0.031247277672457496, 0.02486407604439099, 0.014454504411863774,
    0.02055800672935034, 0.013472632062171967]}, environment: !GuidedSpring {stiffness_N_per_m: 1000.0}}'
  content_hash: bd22c387e318e16c76f4d7a0c7936e9a7d388a29babab0c80dafc9961e94c215
- index: 13
  values:
    reference.speed_m_per_s: 0.03
    velocity_loop.time_constants_s:
    - 0.09754942947055384
    - 0.08659967628336912
    - 0.031247277672457496
    - 0.02486407604439099
    - 0.014454504411863774
    - 0.02055800672935034
    - 0.013472632062171967
    environment.stiffness_N_per_m: 2000.0000000000002
  scenario_text: '{reference: {speed_m_per_s: 0.03}, velocity_loop: !IdealVelocityLoop {time_constants_s:
    [0.09754942947055384, 0.08659967628336912, 0.031247277672457496, 0.02486407604439099, 0.014454504411863774,
    0.02055800672935034, 0.013472632062171967]}, environment: !GuidedSpring {stiffness_N_per_m: 2000.0000000000002}}'
  content_hash: dc9c0134df94d1fdca88be48570b1bd175e247a606519e59d0f78b8a66038061
- index: 14
  values:
    reference.speed_m_per_s: 0.03
    velocity_loop.time_constants_s:
    - 0.09754942947055384
    - 0.08659967628336912
    - 0.031247277672457496
    - 0.02486407604439099
    - 0.014454504411863774
    - 0.02055800672935034
    - 0.013472632062171967
    environment.stiffness_N_per_m: 4000.0
  scenario_text: '{reference: {speed_m_per_s: 0.03}, velocity_loop: !IdealVelocityLoop {time_constants_s:
    [0.09754942947055384, 0.08659967628336912, 0.031247277672457496, 0.02486407604439099, 0.014454504411863774,
    0.02055800672935034, 0.013472632062171967]}, environment: !GuidedSpring {stiffness_N_per_m: 4000.0}}'
  content_hash: c7f5e5aeb06c8b6f881b54aeacfb2d9df4d60659ac6f8353e531c1cff9e4b9e3
- index: 15
  values:
    reference.speed_m_per_s: 0.03
    velocity_loop.time_constants_s:
    - 0.03519099924228121
    - 0.044658140341647015
    - 0.048114291335458456
    - 0.04706439179831565
    - 0.0356679054111508
    - 0.010741030387022456
    - 0.02747723073617245
    environment.stiffness_N_per_m: 250.0
  scenario_text: '{reference: {speed_m_per_s: 0.03}, velocity_loop: !IdealVelocityLoop {time_constants_s:
    [0.03519099924228121, 0.044658140341647015, 0.048114291335458456, 0.04706439179831565, 0.0356679054111508,
    0.010741030387022456, 0.02747723073617245]}, environment: !GuidedSpring {stiffness_N_per_m: 250.0}}'
  content_hash: 222bcf5b719ef204bf316deabfff225f1a0cd3bc2fe3f286db79f0ee68ef33f2
- index: 16
  values:
    reference.speed_m_per_s: 0.03
    velocity_loop.time_constants_s:
    - 0.03519099924228121
    - 0.044658140341647015
    - 0.048114291335458456
    - 0.04706439179831565
    - 0.0356679054111508
    - 0.010741030387022456
    - 0.02747723073617245
    environment.stiffness_N_per_m: 499.99999999999994
  scenario_text: '{reference: {speed_m_per_s: 0.03}, velocity_loop: !IdealVelocityLoop {time_constants_s:
    [0.03519099924228121, 0.044658140341647015, 0.048114291335458456, 0.04706439179831565, 0.0356679054111508,
    0.010741030387022456, 0.02747723073617245]}, environment: !GuidedSpring {stiffness_N_per_m: 499.99999999999994}}'
  content_hash: 5514e303fe59bd69500bdade5742e0c3acaea7702a23e276062ee484b1915fb9
- index: 17
  values:
    reference.speed_m_per_s: 0.03
    velocity_loop.time_constants_s:
    - 0.03519099924228121
    - 0.044658140341647015
    - 0.048114291335458456
    - 0.04706439179831565
    - 0.0356679054111508
    - 0.010741030387022456
    - 0.02747723073617245
    environment.stiffness_N_per_m: 1000.0
  scenario_text: '{reference: {speed_m_per_s: 0.03}, velocity_loop: !IdealVelocityLoop {time_constants_s:
    [0.03519099924228121, 0.044658140341647015, 0.048114291335458456, 0.04706439179831565, 0.0356679054111508,
    0.010741030387022456, 0.02747723073617245]}, environment: !GuidedSpring {stiffness_N_per_m: 1000.0}}'
  content_hash: bb2525c9d176b3e547b8b073fe71c99fe44ecf207a96bd1a5f6924be7d70dc38
- index: 18
  values:
    reference.speed_m_per_s: 0.03
    velocity_loop.time_constants_s:
    - 0.03519099924228121
    - 0.044658140341647015
    - 0.048114291335458456
    - 0.04706439179831565
    - 0.0356679054111508
    - 0.010741030387022456
    - 0.02747723073617245
    environment.stiffness_N_per_m: 2000.0000000000002
  scenario_text: '{reference: {speed_m_per_s: 0.03}, velocity_loop: !IdealVelocityLoop {time_constants_s:
    [0.03519099924228121, 0.044658140341647015, 0.048114291335458456, 0.04706439179831565, 0.0356679054111508,
    0.010741030387022456, 0.02747723073617245]}, environment: !GuidedSpring {stiffness_N_per_m: 2000.0000000000002}}'
  content_hash: 0bfc669b20155d6320ae4bf5f7c883039aadbdee4e63406b0c1afb64cd803cc2
- index: 19
  values:
    reference.speed_m_per_s: 0.03
    velocity_loop.time_constants_s:
    - 0.03519099924228121
    - 0.044658140341647015
    - 0.048114291335458456
    - 0.04706439179831565
    - 0.0356679054111508
    - 0.010741030387022456
    - 0.02747723073617245
    environment.stiffness_N_per_m: 4000.0
  scenario_text: '{reference: {speed_m_per_s: 0.03}, velocity_loop: !IdealVelocityLoop {time_constants_s:
    [0.03519099924228121, 0.044658140341647015, 0.048114291335458456, 0.04706439179831565, 0.0356679054111508,
    0.010741030387022456, 0.02747723073617245]}, environment: !GuidedSpring {stiffness_N_per_m: 4000.0}}'
  content_hash: 71b41917c5986e01d7024ed3bab892c4d5d18d5171551cfe956931396bc2f65b
- index: 20
  values:
    reference.speed_m_per_s: 0.03
    velocity_loop.time_constants_s:
    - 0.04934537856775651
    - 0.05121222722317112
    - 0.01903782426978142
    - 0.019460739365699094
    - 0.024073238234292308
    - 0.018168672973534986
    - 0.009939866649207235
    environment.stiffness_N_per_m: 250.0
  scenario_text: '{reference: {speed_m_per_s: 0.03}, velocity_loop: !IdealVelocityLoop {time_constants_s:
    [0.04934537856775651, 0.05121222722317112, 0.01903782426978142, 0.019460739365699094, 0.024073238234292308,
    0.018168672973534986, 0.009939866649207235]}, environment: !GuidedSpring {stiffness_N_per_m: 250.0}}'
  content_hash: 597eb085c1e7aee312debdacc500dae67217ea2a65799df38078cf6c6c470bbc
- index: 21
  values:
    reference.speed_m_per_s: 0.03
    velocity_loop.time_constants_s:
    - 0.04934537856775651
    - 0.05121222722317112
    - 0.01903782426978142
    - 0.019460739365699094
    - 0.024073238234292308
    - 0.018168672973534986
    - 0.009939866649207235
    environment.stiffness_N_per_m: 499.99999999999994
  scenario_text: '{reference: {speed_m_per_s: 0.03}, velocity_loop: !IdealVelocityLoop {time_constants_s:
    [0.04934537856775651, 0.05121222722317112, 0.01903782426978142, 0.019460739365699094, 0.024073238234292308,
    0.018168672973534986, 0.009939866649207235]}, environment: !GuidedSpring {stiffness_N_per_m: 499.99999999999994}}'
  content_hash: d28c6ddfc7afc22e2f1ed7685741946cd20aa62ae0b9e2e805ec1106143270d0
- index: 22
  values:
    reference.speed_m_per_s: 0.03
    velocity_loop.time_constants_s:
    - 0.04934537856775651
    - 0.05121222722317112
    - 0.01903782426978142
    - 0.019460739365699094
    - 0.024073238234292308
    - 0.018168672973534986
    - 0.009939866649207235
    environment.stiffness_N_per_m: 1000.0
  scenario_text: '{reference: {speed_m_per_s: 0.03}, velocity_loop: !IdealVelocityLoop {time_constants_s:
    [0.04934537856775651, 0.05121222722317112, 0.01903782426978142, 0.019460739365699094, 0.024073238234292308,
    0.018168672973534986, 0.009939866649207235]}, environment: !GuidedSpring {stiffness_N_per_m: 1000.0}}'
  content_hash: 97997a6d44e9d1c0981fc948ba95cfcfce3009b9a54792dc5a8eca3dd746961e
- index: 23
  values:
    reference.speed_m_per_s: 0.03
    velocity_loop.time_constants_s:
    - 0.04934537856775651
    - 0.05121222722317112
    - 0.01903782426978142
    - 0.019460739365699094
    - 0.024073238234292308
    - 0.018168672973534986
    - 0.009939866649207235
    environment.stiffness_N_per_m: 2000.0000000000002
  scenario_text: '{reference: {speed_m_per_s: 0.03}, velocity_loop: !IdealVelocityLoop {time_constants_s:
    [0.04934537856775651, 0.05121222722317112, 0.01903782426978142, 0.019460739365699094, 0.024073238234292308,
    0.018168672973534986, 0.009939866649207235]}, environment: !GuidedSpring {stiffness_N_per_m: 2000.0000000000002}}'
  content_hash: ae46e460d9005eaf5454d6eacd22622c01b5335017da2b0d1be0c0c338e1700f
- index: 24
  values:
    reference.speed_m_per_s: 0.03
    velocity_loop.time_constants_s:
    - 0.04934537856775651
    - 0.05121222722317112
    - 0.01903782426978142
    - 0.019460739365699094
    - 0.024073238234292308
    - 0.018168672973534986
    - 0.009939866649207235
    environment.stiffness_N_per_m: 4000.0
  scenario_text: '{reference: {speed_m_per_s: 0.03}, velocity_loop: !IdealVelocityLoop {time_constants_s:
    [0.04934537856775651, 0.05121222722317112, 0.01903782426978142, 0.019460739365699094, 0.024073238234292308,
    0.018168672973534986, 0.009939866649207235]}, environment: !GuidedSpring {stiffness_N_per_m: 4000.0}}'
  content_hash: 5ca604baad2f45d41df6f86a79948d5611417fd9ec0e0cc685a03300edf8d0f9
