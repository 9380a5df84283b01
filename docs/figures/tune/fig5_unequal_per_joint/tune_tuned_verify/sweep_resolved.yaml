sweep: tune_tuned_verify
sweep_file: /work/wt-fidelity/docs/figures/tune/fig5_unequal_per_joint/tune_tuned_verify.yaml
description: 'hybrid-sim tune: the tuned gains over the uncertainty box'
base:
  file: /work/wt-fidelity/docs/figures/tune/fig5_unequal_per_joint/tune_tuned.yaml
  scenario: tune_tuned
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
  content_hash: f914e4190c0a663777548ecf9d82c376a955db3451c2eb7ffa50c5da33d004c2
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
  content_hash: a0f68cb8a873c48dd5a4ec5f3dfdc235a610857a6c41ab0aa0fae6790d4d15e1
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
  content_hash: abc8631b516d2beb7dc4ea5e20c518aa204a0840c8c8eee720151291ff09001f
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
  content_hash: 0bac1808698bd3bd8de711fd2c26e54a810d7616d0f3b5aa24c38802b78b6d72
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
  content_hash: 87fdadfda0bb93318b9bb40bee0ef595db95053dd7a1d321e272f6bcb5bb633e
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
  content_hash: f1a13ccd5330c9bbd2ae7f58a7fb19796233f2722751a89ab02f2054aa42ac9d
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
  content_hash: e143da489a12a07e9d9e69ead3860f25137247625a76c609e32e832b3d632d7a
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
  content_hash: 94fcf5e4a55c77bf396a658f82a3714fbdf680a0bf7ed4101e7cd53f71a2eb3a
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
  content_hash: 8dda71a68578aa00d1e10fe39f5a13bfb42df50f915976150cc7da9c75c89174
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
  content_hash: b13dc860ad60d788305eb069b2250815ba080dd6a27bf1feab60dcda5d57b0ce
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
  content_hash: 9c274d8ebbf84ac0c6ed5507dc3a01f92c7f56969cd0ec2ce872ba0433ca721d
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
  content_hash: 9f8151d5924ce32f44432224f0f31f603b085329ded8d9b3ca1768719d73018a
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
  content_hash: 0df16cb3b7de3af6810282118dbf3769405085d49af21a553b0c7966c1a20bda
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
  content_hash: 44ddd5b7a21fa9645cc071a6e966af9b2a591f1fd377ed7567ebcd698f98279c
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
  content_hash: b80444b1fea260a5094dffe5f6ae889d7324298d85eafbb9b50ac17df76afc52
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
  content_hash: dbc3a8178e0a9e4c941441d166d960f542b18afd6496c39da541619d9a026b2e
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
  content_hash: a41e9aeb56851cceb402f288bcd49ef548e190e227ce866f6b494bc7edceeab4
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
  content_hash: a43e007ac486337b1ba4d3af0f23de05d7e2bb448cb470961567adcbd09305d2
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
  content_hash: e84a7d6cf4d264f3e8eb6189ed8cd5fe4b160e4ffe69c632ea2bb59cc7c00c98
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
  content_hash: eee664238cd19dbd4b02f0424bf9fe775350af658bc771b2178fe97452c90ebc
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
  content_hash: 73a6ffbcea81b1c5cbac2604880c5542b2bea522ac588de3d8632f57d94b94f1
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
  content_hash: a96ee23eb417283f976cacf8376fc140bb71f613d3db50e3e65dd522c55e0fd5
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
  content_hash: f874ad844197fe991554debf09111dbf56838d267f45b8b7a6243ccce02ee4f0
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
  content_hash: 1ebadc59991f16e1f3969f968ce8b038187f666a4813bb91ef26ffb8a716b4d0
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
  content_hash: 30dc7765240b928b710d82b26d9659fc41147c298d885a8849d30984fcc8ac4a
