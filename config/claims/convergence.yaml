# Written by tools/convergence_study.py; read by `ebf_identifier reproduce`. Do not edit by hand.
made:
  command: tools/env.sh python tools/convergence_study.py
  date: '2026-12-25T13:26:14+00:00'
  commit: 04df2f1 (the code its Radau runs and HPCG sweep ran; the HPCG fix d03a4cb, no spurious restarts
    at time-dependent inputs, came after, so this run's column is the reference for the current code)
  radau_rtol: 1.0e-10
  tolerances:
  - 1.0e-05
  - 1.0e-06
  - 1.0e-07
  - 1.0e-08
  runtime_s: 4094.2
  radau_check:
    scenario: ebf_transition_rows
    rtol: 1.0e-09
    worst: q max_id
    relative: 9.423432602646972e-11
  sinusoid_sweep:
    date: '2026-12-25T13:31:33+00:00'
    commit: 5e4104b6049391e96acd9e9424b1c08217266fc3
    why: ebf_sinusoid moved from fixed-step Hamming to HPCG after the study; its HPCG runs were made again
      against the same Radau numbers (--reuse-radau)
sweep:
  ebf_sinusoid:
    integrator: hpcg
    deviation:
      1e-05:
        worst: (2) rms_ratio
        relative: 2.2597468130103557e-08
      1e-06:
        worst: g22 mean
        relative: 1.1202331114400572e-08
      1e-07:
        worst: g11 mean
        relative: 2.66391011532188e-09
      1e-08:
        worst: (1) rms_ratio
        relative: 3.3417473839087533e-09
  ebf_transition_row1_four:
    integrator: hpcg
    deviation:
      1e-05:
        worst: (1) typical
        relative: 6.328615888911404
      1e-06:
        worst: (1) typical
        relative: 0.6241673942536852
      1e-07:
        worst: (1) typical
        relative: 0.02354103365449123
      1e-08:
        worst: (1) typical
        relative: 0.0034200505151456605
  ebf_transition_row1_six:
    integrator: hpcg
    deviation:
      1e-05:
        worst: (1) peak
        relative: 2.2005498893474957
      1e-06:
        worst: (1) typical
        relative: 0.028010882204534543
      1e-07:
        worst: (1) typical
        relative: 0.002898425240496353
      1e-08:
        worst: (1) typical
        relative: 0.00025413728404226793
  ebf_transition_row1_two:
    integrator: hpcg
    deviation:
      1e-05:
        worst: (1) typical
        relative: 6.455783621091932
      1e-06:
        worst: (1) typical
        relative: 0.5497940520793572
      1e-07:
        worst: (1) typical
        relative: 6.413177202383031e-05
      1e-08:
        worst: (1) typical
        relative: 0.00025505573129083455
  ebf_transition_rows:
    integrator: hpcg
    deviation:
      1e-05:
        worst: q max_id
        relative: 2.567029633329281
      1e-06:
        worst: (2) typical
        relative: 0.15358666392890627
      1e-07:
        worst: q max_id
        relative: 0.005185502801133665
      1e-08:
        worst: (2) typical
        relative: 0.0005713509454598439
  ebf_transition_rows_G0_zero:
    integrator: hpcg
    deviation:
      1e-05:
        worst: (3) ratio_q
        relative: 0.129406875192536
      1e-06:
        worst: (3) ratio_q
        relative: 0.001400861350409735
      1e-07:
        worst: (3) ratio_q
        relative: 2.4437201928453145e-05
      1e-08:
        worst: g32 final
        relative: 2.2714132580237064e-07
  spring_stiffness_G0_zero_ramp:
    integrator: rk4
    deviation:
      1e-05:
        worst: x2 ratio_rms
        relative: 3.6176164370716267e-07
      1e-06:
        worst: x2 ratio_rms
        relative: 3.6176164370716267e-07
      1e-07:
        worst: x2 ratio_rms
        relative: 3.6176164370716267e-07
      1e-08:
        worst: x2 ratio_rms
        relative: 3.6176164370716267e-07
  spring_stiffness_G0_zero_step:
    integrator: rk4
    deviation:
      1e-05:
        worst: (1) max_after
        relative: 6.197657886800367e-06
      1e-06:
        worst: (1) max_after
        relative: 6.197657886800367e-06
      1e-07:
        worst: (1) max_after
        relative: 6.197657886800367e-06
      1e-08:
        worst: (1) max_after
        relative: 6.197657886800367e-06
  spring_stiffness_damping_G0_zero_ramp:
    integrator: rk4
    deviation:
      1e-05:
        worst: x2 ratio_rms
        relative: 3.6151721326880884e-07
      1e-06:
        worst: x2 ratio_rms
        relative: 3.6151721326880884e-07
      1e-07:
        worst: x2 ratio_rms
        relative: 3.6151721326880884e-07
      1e-08:
        worst: x2 ratio_rms
        relative: 3.6151721326880884e-07
  spring_stiffness_damping_G0_zero_step:
    integrator: rk4
    deviation:
      1e-05:
        worst: (1) max_after
        relative: 6.014914489844589e-06
      1e-06:
        worst: (1) max_after
        relative: 6.014914489844589e-06
      1e-07:
        worst: (1) max_after
        relative: 6.014914489844589e-06
      1e-08:
        worst: (1) max_after
        relative: 6.014914489844589e-06
  spring_stiffness_damping_ramp:
    integrator: rk4
    deviation:
      1e-05:
        worst: (1) peak_x2
        relative: 2.0756027429506256e-06
      1e-06:
        worst: (1) peak_x2
        relative: 2.0756027429506256e-06
      1e-07:
        worst: (1) peak_x2
        relative: 2.0756027429506256e-06
      1e-08:
        worst: (1) peak_x2
        relative: 2.0756027429506256e-06
  spring_stiffness_damping_step:
    integrator: rk4
    deviation:
      1e-05:
        worst: (1) peak_x2
        relative: 2.579061502107078e-06
      1e-06:
        worst: (1) peak_x2
        relative: 2.579061502107078e-06
      1e-07:
        worst: (1) peak_x2
        relative: 2.579061502107078e-06
      1e-08:
        worst: (1) peak_x2
        relative: 2.579061502107078e-06
  spring_stiffness_input_ramp:
    integrator: rk4
    deviation:
      1e-05:
        worst: (1) peak_x2
        relative: 0.0010106466626029658
      1e-06:
        worst: (1) peak_x2
        relative: 0.0010106466626029658
      1e-07:
        worst: (1) peak_x2
        relative: 0.0010106466626029658
      1e-08:
        worst: (1) peak_x2
        relative: 0.0010106466626029658
  spring_stiffness_input_step:
    integrator: rk4
    deviation:
      1e-05:
        worst: x2 rms_id
        relative: 8.276374467194009e-06
      1e-06:
        worst: x2 rms_id
        relative: 8.276374467194009e-06
      1e-07:
        worst: x2 rms_id
        relative: 8.276374467194009e-06
      1e-08:
        worst: x2 rms_id
        relative: 8.276374467194009e-06
  spring_stiffness_ramp:
    integrator: rk4
    deviation:
      1e-05:
        worst: x2 rms_id
        relative: 1.4895379853433168e-06
      1e-06:
        worst: x2 rms_id
        relative: 1.4895379853433168e-06
      1e-07:
        worst: x2 rms_id
        relative: 1.4895379853433168e-06
      1e-08:
        worst: x2 rms_id
        relative: 1.4895379853433168e-06
  spring_stiffness_step:
    integrator: rk4
    deviation:
      1e-05:
        worst: (2) of_value
        relative: 4.313529920606069e-06
      1e-06:
        worst: (2) of_value
        relative: 4.313529920606069e-06
      1e-07:
        worst: (2) of_value
        relative: 4.313529920606069e-06
      1e-08:
        worst: (2) of_value
        relative: 4.313529920606069e-06
verdicts:
  ebf_sinusoid:
    radau: reproduced
    1e-05: reproduced
    1e-06: reproduced
    1e-07: reproduced
    1e-08: reproduced
  ebf_transition_row1_four:
    radau: reproduced
    1e-05: reproduced
    1e-06: reproduced
    1e-07: reproduced
    1e-08: reproduced
  ebf_transition_row1_six:
    radau: reproduced
    1e-05: reproduced
    1e-06: reproduced
    1e-07: reproduced
    1e-08: reproduced
  ebf_transition_row1_two:
    radau: partly
    1e-05: partly
    1e-06: partly
    1e-07: partly
    1e-08: partly
  ebf_transition_rows:
    radau: reproduced
    1e-05: reproduced
    1e-06: reproduced
    1e-07: reproduced
    1e-08: reproduced
  ebf_transition_rows_G0_zero:
    radau: partly
    1e-05: partly
    1e-06: partly
    1e-07: partly
    1e-08: partly
  spring_stiffness_G0_zero_ramp:
    radau: extra (no thesis claim)
    1e-05: extra (no thesis claim)
    1e-06: extra (no thesis claim)
    1e-07: extra (no thesis claim)
    1e-08: extra (no thesis claim)
  spring_stiffness_G0_zero_step:
    radau: not reproduced
    1e-05: not reproduced
    1e-06: not reproduced
    1e-07: not reproduced
    1e-08: not reproduced
  spring_stiffness_damping_G0_zero_ramp:
    radau: extra (no thesis claim)
    1e-05: extra (no thesis claim)
    1e-06: extra (no thesis claim)
    1e-07: extra (no thesis claim)
    1e-08: extra (no thesis claim)
  spring_stiffness_damping_G0_zero_step:
    radau: not reproduced
    1e-05: not reproduced
    1e-06: not reproduced
    1e-07: not reproduced
    1e-08: not reproduced
  spring_stiffness_damping_ramp:
    radau: partly
    1e-05: partly
    1e-06: partly
    1e-07: partly
    1e-08: partly
  spring_stiffness_damping_step:
    radau: partly
    1e-05: partly
    1e-06: partly
    1e-07: partly
    1e-08: partly
  spring_stiffness_input_ramp:
    radau: reproduced
    1e-05: reproduced
    1e-06: reproduced
    1e-07: reproduced
    1e-08: reproduced
  spring_stiffness_input_step:
    radau: reproduced
    1e-05: reproduced
    1e-06: reproduced
    1e-07: reproduced
    1e-08: reproduced
  spring_stiffness_ramp:
    radau: reproduced
    1e-05: reproduced
    1e-06: reproduced
    1e-07: reproduced
    1e-08: reproduced
  spring_stiffness_step:
    radau: reproduced
    1e-05: reproduced
    1e-06: reproduced
    1e-07: reproduced
    1e-08: reproduced
converged:
  ebf_sinusoid:
    (1) typical_linear: 3.533779584001776
    (1) typical_identifier: 0.00036690818801684655
    (1) ratio: 0.00010382882669816855
    (1) rms_ratio: 1245.0219276116045
    (2) typical_linear: 4.767532988967442
    (2) typical_identifier: 0.0020198605337727106
    (2) ratio: 0.00042366996483230926
    (2) rms_ratio: 195.89679313051423
    (3) rms_ratio: 1.3362320862803136
    (3) typical_linear: 2.5682637299513447
    (3) typical_identifier: 1.1635114414553578
    (4) max_linear: 0.0017409868003895393
    V max_id: 0.0005348963108221527
    V rms_id: 0.00013128401086535466
    V max_linear: 0.3466358211608842
    V rms_linear: 0.1630489656836994
    V ratio_rms: 1241.9560052207955
    gamma max_id: 2.152321329995069e-05
    gamma rms_id: 2.8623210203463227e-06
    gamma max_linear: 0.001541562791113324
    gamma rms_linear: 0.0005608334540631881
    gamma ratio_rms: 195.93660182648935
    q max_id: 0.0008462166068844198
    q rms_id: 0.0001643770854851999
    q max_linear: 0.0006119889583427011
    q rms_linear: 0.00021674769650311502
    q ratio_rms: 1.3186004354763332
    theta max_id: 0.0
    theta rms_id: 0.0
    theta max_linear: 0.0017409868003895393
    theta rms_linear: 0.000553403261275863
    g11 final: -0.049072698183297944
    g11 mean: -0.0498835264120809
    g11 reference_final: -0.04790052567600353
    g11 reference_mean: -0.04995280480402792
    g22 final: -1.124219708704198
    g22 mean: -1.14521818684119
    g22 reference_final: -1.0853919860409194
    g22 reference_mean: -1.1132420588923846
    g32 final: 22.891657276978883
    g32 mean: 23.468320228532058
    g32 reference_final: 21.802451568581787
    g32 reference_mean: 22.981812773547514
  ebf_transition_row1_four:
    (1) fell: 62.1510435802673
    (1) typical: 7.064700300337677e-07
    (1) peak: 1.6517482574391842e-05
    V max_id: 1.0265787793173331e-05
    V rms_id: 3.6220396161569293e-06
    V max_linear: 58.285771216055366
    V rms_linear: 36.251668315515325
    V ratio_rms: 10008633.851989508
    gamma max_id: 0.0035600566945098583
    gamma rms_id: 0.002667898016809534
    gamma max_linear: 0.2358008516892796
    gamma rms_linear: 0.12782061441017542
    gamma ratio_rms: 47.91060737885048
    q max_id: 0.02724301736170203
    q rms_id: 0.01966792004157465
    q max_linear: 0.01629646119507531
    q rms_linear: 0.007122467949965733
    q ratio_rms: 0.36213630800359387
    theta max_id: 0.0
    theta rms_id: 0.0
    theta max_linear: 0.11455634598803799
    theta rms_linear: 0.05199035886052327
    g11 final: -0.051280014621615654
    g11 mean: -0.050392194876441844
    g11 reference_final: -0.05179323876150008
    g11 reference_mean: -0.047508395932831765
    g14 final: -26.393669309170672
    g14 mean: -26.4681238846
    g14 reference_final: -17.225181198629752
    g14 reference_mean: -19.10051158716527
    h12 final: -0.15193766772808318
    h12 mean: -0.11807372703999898
    h12 reference_final: -0.035473323939042324
    h12 reference_mean: -0.04410458739549014
    h13 final: -0.4123128252974299
    h13 mean: -0.38941112456422317
    h13 reference_final: -0.14451536493850783
    h13 reference_mean: -0.19400728209960014
  ebf_transition_row1_six:
    (1) fell: 62.15104358026866
    (1) typical: 9.542247731508151e-07
    (1) peak: 1.2649371701252512e-05
    V max_id: 7.861716518675621e-06
    V rms_id: 2.913468863835464e-06
    V max_linear: 58.28577121605694
    V rms_linear: 36.25166831551541
    V ratio_rms: 12442785.562427996
    gamma max_id: 0.0035600566945099
    gamma rms_id: 0.0026678980168095344
    gamma max_linear: 0.23580085168929382
    gamma rms_linear: 0.12782061441017628
    gamma ratio_rms: 47.9106073788508
    q max_id: 0.027243017361702322
    q rms_id: 0.01966792004157463
    q max_linear: 0.016296461195078694
    q rms_linear: 0.007122467949966781
    q ratio_rms: 0.36213630800364743
    theta max_id: 0.0
    theta rms_id: 0.0
    theta max_linear: 0.1145563459880519
    theta rms_linear: 0.051990358860525686
    g11 final: -0.0512267313337315
    g11 mean: -0.05041049507354592
    g11 reference_final: -0.05179323876150026
    g11 reference_mean: -0.04750839593283176
    g12 final: -6.824955707493826
    g12 mean: -6.507121929256703
    g12 reference_final: -14.838054224811536
    g12 reference_mean: -12.988666352697955
    g14 final: -26.42139444458861
    g14 mean: -26.48022334425143
    g14 reference_final: -17.225181198629787
    g14 reference_mean: -19.100511587165272
    h11 final: 8.072495643772681
    h11 mean: 8.178844283856844
    h11 reference_final: 3.4077664564392385
    h11 reference_mean: 4.970155965359448
    h12 final: -0.1375664305292712
    h12 mean: -0.110541227374498
    h12 reference_final: -0.035473323939042525
    h12 reference_mean: -0.04410458739549016
    h13 final: -0.40311684262687575
    h13 mean: -0.3848193872556083
    h13 reference_final: -0.14451536493850797
    h13 reference_mean: -0.19400728209960014
  ebf_transition_row1_two:
    (1) fell: 62.15104358026767
    (1) typical: 9.814084629253166e-07
    (1) peak: 2.3997119128375696e-05
    (2) rms_six: 2.9858511832349764e-06
    (2) rms_four: 3.7133969037534093e-06
    (2) rms_two: 5.043325772386574e-06
    V max_id: 1.4914459967485527e-05
    V rms_id: 4.920045506890719e-06
    V max_linear: 58.28577121605528
    V rms_linear: 36.25166831551532
    V ratio_rms: 7368157.116584271
    gamma max_id: 0.0035600566945098583
    gamma rms_id: 0.002667898016809534
    gamma max_linear: 0.23580085168928178
    gamma rms_linear: 0.12782061441017523
    gamma ratio_rms: 47.91060737885041
    q max_id: 0.027243017361702055
    q rms_id: 0.01966792004157465
    q max_linear: 0.016296461195075544
    q rms_linear: 0.0071224679499658355
    q ratio_rms: 0.36213630800359903
    theta max_id: 0.0
    theta rms_id: 0.0
    theta max_linear: 0.11455634598804007
    theta rms_linear: 0.051990358860523216
    g11 final: -0.05190224429042862
    g11 mean: -0.05070503873068526
    g11 reference_final: -0.0517932387615001
    g11 reference_mean: -0.047508395932831765
    h12 final: -0.18259082603740961
    h12 mean: -0.1342232636046945
    h12 reference_final: -0.03547332393904234
    h12 reference_mean: -0.04410458739549015
  ebf_transition_rows:
    (1) rms_ratio_V: 7374762.353957397
    (1) rms_ratio_gamma: 84060.43668477671
    (2) typical: 0.013166774710174212
    V max_id: 1.4914459967485527e-05
    V rms_id: 4.920045506879823e-06
    V max_linear: 58.28577121605568
    V rms_linear: 36.251668315515275
    V ratio_rms: 7368157.11660058
    gamma max_id: 7.6978727461917e-06
    gamma rms_id: 1.5210601118935257e-06
    gamma max_linear: 0.23580085168928544
    gamma rms_linear: 0.12782061441017598
    gamma ratio_rms: 84033.9007056438
    q max_id: 7.624618437917434e-06
    q rms_id: 2.445170407998184e-06
    q max_linear: 0.016296461195076682
    q rms_linear: 0.007122467949966041
    q ratio_rms: 2912.8718091255955
    theta max_id: 0.0
    theta rms_id: 0.0
    theta max_linear: 0.11455634598804301
    theta rms_linear: 0.05199035886052432
    g11 final: -0.05190224429042914
    g11 mean: -0.05070503873068569
    g11 reference_final: -0.05179323876150021
    g11 reference_mean: -0.04750839593283175
    g22 final: -1.8005199245784107
    g22 mean: -1.6509780415921274
    g22 reference_final: -0.40604611796992185
    g22 reference_mean: -0.5864622020529736
    g32 final: 21.67890366927774
    g32 mean: 22.059346259572653
    g32 reference_final: 5.905054265971751
    g32 reference_mean: 9.663898379334011
    h12 final: -0.18259082603740884
    h12 mean: -0.13422326360469092
    h12 reference_final: -0.035473323939042484
    h12 reference_mean: -0.044104587395490134
    h22 final: 0.028783380700499225
    h22 mean: 0.01801779048017786
    h22 reference_final: -0.0011562705051751073
    h22 reference_mean: -0.0012762478627526019
    h33 final: 0.2612210268919287
    h33 mean: 0.36595431694609054
    h33 reference_final: 0.2291112938849119
    h33 reference_mean: 0.2844487725953081
  ebf_transition_rows_G0_zero:
    (1) differ_g11: 0.4174455543675357
    (1) differ_g22: 0.04486921572780964
    (1) differ_g32: 1.1714797327694413
    (1) differ_h12: 0.4905977238768726
    (1) differ_h22: 0.028038799457143517
    (1) differ_h33: 0.5896899016510077
    (3) ratio_V: 1.350246882336825
    (3) ratio_gamma: 0.8852453897038896
    (3) ratio_q: 8.61764069914287
    V max_id: 4.8413944973013656e-05
    V rms_id: 8.700542542057719e-06
    V max_linear: 58.285771216056034
    V rms_linear: 36.25166831551532
    V ratio_rms: 4166598.5931656198
    gamma max_id: 3.5051344490930926e-05
    gamma rms_id: 3.5765915832108094e-06
    gamma max_linear: 0.23580085168928677
    gamma rms_linear: 0.12782061441017478
    gamma ratio_rms: 35738.10747925167
    q max_id: 9.728384955552845e-05
    q rms_id: 2.3786745169176353e-05
    q max_linear: 0.016296461195076845
    q rms_linear: 0.007122467949966011
    q ratio_rms: 299.43011956068455
    theta max_id: 0.0
    theta rms_id: 0.0
    theta max_linear: 0.1145563459880452
    theta rms_linear: 0.051990358860523625
    g11 final: -0.03023588314969168
    g11 mean: -0.027569599960489004
    g11 reference_final: -0.0517932387615
    g11 reference_mean: -0.047508395932831765
    g22 final: -1.7197320076602824
    g22 mean: -1.5497131594532727
    g22 reference_final: -0.40604611796992024
    g22 reference_mean: -0.5864622020529734
    g32 final: -3.7174926079422073
    g32 mean: -2.435060301506962
    g32 reference_final: 5.905054265971712
    g32 reference_mean: 9.66389837933401
    h12 final: -0.35844132348021723
    h12 mean: -0.3109976478196207
    h12 reference_final: -0.03547332393904227
    h12 reference_mean: -0.044104587395490134
    h22 final: 0.027976329261339312
    h22 mean: 0.017870743798689817
    h22 reference_final: -0.0011562705051751034
    h22 reference_mean: -0.001276247862752602
    h33 final: 0.6366429389455222
    h33 mean: 0.35877781264307
    h33 reference_final: 0.22911129388491047
    h33 reference_mean: 0.2844487725953081
  spring_stiffness_G0_zero_ramp:
    x1 max_id: 0.0
    x1 rms_id: 0.0
    x1 max_linear: 0.044770210860503035
    x1 rms_linear: 0.03388837528796495
    x2 max_id: 0.003928883281911908
    x2 rms_id: 0.0007922809084641438
    x2 max_linear: 0.003347948762664834
    x2 rms_linear: 0.0014208704070614044
    x2 ratio_rms: 1.7933922070844759
    g21 final: -1.1261623803262584
    g21 mean: -1.1976249900847378
    g21 reference_final: -1.1261586808154904
    g21 reference_mean: -1.096949061272999
    g22 final: -1.3488789892402686
    g22 mean: -1.2887718647063848
    g22 reference_final: -5.0
    g22 reference_mean: -5.0
  spring_stiffness_G0_zero_step:
    (1) peak: 20.384139393552882
    (1) t_peak: 0.26
    (1) max_after: 0.09359296404353978
    (2) worst: 0.08479289912399213
    (2) of_variation: 0.6721092755468547
    (2) of_value: 0.07567357865484438
    x1 max_id: 0.0
    x1 rms_id: 0.0
    x1 max_linear: 0.044798480464708246
    x1 rms_linear: 0.03716685057073788
    x2 max_id: 0.012429256965471591
    x2 rms_id: 0.0011272702831659185
    x2 max_linear: 0.0034023843676692003
    x2 rms_linear: 0.0014433147072195774
    x2 ratio_rms: 1.280362596950621
    g21 final: -1.1261595281356127
    g21 mean: -1.125951650072989
    g21 reference_final: -1.12615939432617
    g21 reference_mean: -1.1109078413622806
    g22 final: -4.26253803834973
    g22 mean: -4.2190316938864445
    g22 reference_final: -5.0
    g22 reference_mean: -5.0
  spring_stiffness_damping_G0_zero_ramp:
    x1 max_id: 0.0
    x1 rms_id: 0.0
    x1 max_linear: 0.04477065133392749
    x1 rms_linear: 0.03402516503719418
    x2 max_id: 0.003929027998112372
    x2 rms_id: 0.000792339766706311
    x2 max_linear: 0.003324059704392342
    x2 rms_linear: 0.0014161011624863474
    x2 ratio_rms: 1.7872397953380017
    g21 final: -1.1261634253018322
    g21 mean: -1.1986868694703203
    g21 reference_final: -1.12615836791373
    g21 reference_mean: -1.0968070298811408
    g22 final: -1.3501879402568726
    g22 mean: -1.2899128216970617
    g22 reference_final: -5.12615836791373
    g22 reference_mean: -5.09680702988114
  spring_stiffness_damping_G0_zero_step:
    (1) peak: 20.384395633270934
    (1) t_peak: 0.26
    (1) max_after: 0.09322712609857017
    (2) worst: 0.09100074227023547
    (2) of_variation: 0.7213160057518104
    (2) of_value: 0.0812245409295076
    (3) worst: 0.8592582676642575
    (3) of_variation: 6.8108976485077015
    (3) of_value: 0.16781207482397753
    x1 max_id: 0.0
    x1 rms_id: 0.0
    x1 max_linear: 0.044798574400109537
    x1 rms_linear: 0.037291344514574484
    x2 max_id: 0.012429562046499781
    x2 rms_id: 0.0011274183432018084
    x2 max_linear: 0.003377855294066541
    x2 rms_linear: 0.0014385828157847797
    x2 ratio_rms: 1.2759973477984052
    g21 final: -1.1261595439704009
    g21 mean: -1.126889012493872
    g21 reference_final: -1.1261593275964916
    g21 reference_mean: -1.1107649301191433
    g22 final: -4.266901059932234
    g22 mean: -4.223290860944042
    g22 reference_final: -5.126159327596492
    g22 reference_mean: -5.110764930119144
  spring_stiffness_damping_ramp:
    (1) peak_x1: 0.0
    (1) peak_x2: 0.021611502141199557
    (2) worst: 0.0050776860046932715
    (2) of_variation: 0.04024850740115402
    (2) of_value: 0.0045851920282475285
    (3) worst: 0.10924010361912995
    (3) of_variation: 0.8658966141178278
    (3) of_value: 0.021388553222270405
    x1 max_id: 0.0
    x1 rms_id: 0.0
    x1 max_linear: 0.04477065133392749
    x1 rms_linear: 0.034025165037193945
    x2 max_id: 7.15141937753655e-06
    x2 rms_id: 2.694296087306004e-06
    x2 max_linear: 0.003324059704392337
    x2 rms_linear: 0.001416101162486321
    x2 ratio_rms: 525.592257346246
    g21 final: -1.1261585090919246
    g21 mean: -1.097548308431394
    g21 reference_final: -1.12615836791373
    g21 reference_mean: -1.0968070298811408
    g22 final: -5.0169182642946
    g22 mean: -5.014050820248349
    g22 reference_final: -5.12615836791373
    g22 reference_mean: -5.09680702988114
  spring_stiffness_damping_step:
    (1) peak_x1: 0.0
    (1) peak_x2: 0.02136104662423889
    (2) worst: 0.003920333066256276
    (2) of_variation: 0.031074460691444723
    (2) of_value: 0.0034991720468810516
    (3) worst: 0.09983907904355149
    (3) of_variation: 0.791372948363177
    (3) of_value: 0.019498448409878938
    x1 max_id: 0.0
    x1 rms_id: 0.0
    x1 max_linear: 0.044798574400109537
    x1 rms_linear: 0.037291344514574505
    x2 max_id: 1.54580969965179e-05
    x2 rms_id: 3.3327298125963845e-06
    x2 max_linear: 0.0033778552940665965
    x2 rms_linear: 0.0014385828157847669
    x2 ratio_rms: 431.6529981961033
    g21 final: -1.1261593518558493
    g21 mean: -1.1113076788907728
    g21 reference_final: -1.1261593275964916
    g21 reference_mean: -1.1107649301191436
    g22 final: -5.02632024855294
    g22 mean: -5.024814777547868
    g22 reference_final: -5.126159327596492
    g22 reference_mean: -5.110764930119144
  spring_stiffness_input_ramp:
    (1) peak_x1: 0.0
    (1) peak_x2: 0.007261925842534969
    (2) g21: -1.0465680382600357
    (2) h21: 0.9293258512198578
    (2) a21: -1.126158682195452
    (2) b21: 1.0000000000000384
    (2) term: 0.02826966033219054
    (3) g21_step: -1.045870560200266
    (3) g21_ramp: -1.0465680382600357
    (3) h21_step: 0.9287056754753206
    (3) h21_ramp: 0.9293258512198578
    x1 max_id: 0.0
    x1 rms_id: 0.0
    x1 max_linear: 0.04477020891792538
    x1 rms_linear: 0.033884218314300656
    x2 max_id: 2.4187459425964453e-06
    x2 rms_id: 7.287254413312408e-07
    x2 max_linear: 0.0033573563502289367
    x2 rms_linear: 0.0014228975403991467
    x2 ratio_rms: 1952.5838672515501
    g21 final: -1.0465680382600357
    g21 mean: -1.0343303595337834
    g21 reference_final: -1.126158682195452
    g21 reference_mean: -1.0969556901517434
    h21 final: 0.9293258512198578
    h21 mean: 0.9466587808820143
    h21 reference_final: 1.0000000000000384
    h21 reference_mean: 1.0000496673875674
  spring_stiffness_input_step:
    (1) peak_x1: 0.0
    (1) peak_x2: 0.003259954784318618
    (2) g21: -1.045870560200266
    (2) h21: 0.9287056754753206
    (2) a21: -1.1261593947468362
    (2) b21: 1.0000000000000013
    (2) term: 0.028517729957510507
    x1 max_id: 0.0
    x1 rms_id: 0.0
    x1 max_linear: 0.04479847987253621
    x1 rms_linear: 0.03715994382874915
    x2 max_id: 2.3628486770649326e-06
    x2 rms_id: 7.669082730028781e-07
    x2 max_linear: 0.003423064277401376
    x2 rms_linear: 0.001450401865147941
    x2 ratio_rms: 1891.232519201808
    g21 final: -1.045870560200266
    g21 mean: -1.0389386518159809
    g21 reference_final: -1.1261593947468362
    g21 reference_mean: -1.1109225179887379
    h21 final: 0.9287056754753206
    h21 mean: 0.9382456865723966
    h21 reference_final: 1.0000000000000013
    h21 reference_mean: 1.0000897199532837
  spring_stiffness_ramp:
    (1) peak_x1: 0.0
    (1) peak_x2: 0.02012141582049925
    (2) worst: 0.0015459487287776685
    (2) of_variation: 0.012254002013849916
    (2) of_value: 0.0013958055679472144
    x1 max_id: 0.0
    x1 rms_id: 0.0
    x1 max_linear: 0.04477021086050298
    x1 rms_linear: 0.03388837528796461
    x2 max_id: 6.699269190904578e-06
    x2 rms_id: 2.5164256340804726e-06
    x2 max_linear: 0.0033479487626645564
    x2 rms_linear: 0.0014208704070613584
    x2 ratio_rms: 564.6383456829468
    g21 final: -1.1261586768175067
    g21 mean: -1.096756936152563
    g21 reference_final: -1.1261586808154904
    g21 reference_mean: -1.096949061272999
  spring_stiffness_step:
    (1) peak_x1: 0.0
    (1) peak_x2: 0.020831773451703638
    (2) worst: 0.00045780698660458086
    (2) of_variation: 0.0036287982282236985
    (2) of_value: 0.0004085706865488757
    x1 max_id: 0.0
    x1 rms_id: 0.0
    x1 max_linear: 0.04479848046470819
    x1 rms_linear: 0.037166850570737486
    x2 max_id: 1.507723280813611e-05
    x2 rms_id: 3.110879951276555e-06
    x2 max_linear: 0.0034023843676692263
    x2 rms_linear: 0.0014433147072196065
    x2 ratio_rms: 463.9570571109116
    g21 final: -1.1261593936071708
    g21 mean: -1.1107454480435393
    g21 reference_final: -1.12615939432617
    g21 reference_mean: -1.1109078413622806
