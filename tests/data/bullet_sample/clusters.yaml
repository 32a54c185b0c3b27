# 30 simulated clusters with a 2.0" radial gas - dark-matter offset (b_r = +2.0, b_t = 0);
# written by bayeswl.bullet_sample.make_sample(seed=2013). True DM positions (arcsec about each centre):
#   sim00: (21.853, 62.493)
#   sim01: (42.988, -26.795)
#   sim02: (-53.665, -21.113)
#   sim03: (17.020, -36.473)
#   sim04: (4.836, 46.079)
#   sim05: (40.126, 49.959)
#   sim06: (55.488, -34.496)
#   sim07: (43.257, 34.675)
#   sim08: (-40.516, -54.219)
#   sim09: (-49.953, -14.337)
#   sim10: (42.556, -42.272)
#   sim11: (23.124, -58.217)
#   sim12: (-28.861, -60.464)
#   sim13: (-16.064, -65.795)
#   sim14: (57.658, -8.375)
#   sim15: (63.393, 19.664)
#   sim16: (-52.370, -14.832)
#   sim17: (20.950, -49.880)
#   sim18: (-26.429, 54.203)
#   sim19: (-7.105, 60.959)
#   sim20: (44.784, -7.068)
#   sim21: (-65.304, 7.743)
#   sim22: (59.138, 0.866)
#   sim23: (40.938, 5.109)
#   sim24: (13.315, 59.545)
#   sim25: (-62.270, 22.581)
#   sim26: (-44.026, 10.476)
#   sim27: (57.517, 8.634)
#   sim28: (-1.208, 57.914)
#   sim29: (55.204, -10.259)
name: simulated_bullet_sample
defaults:
  z_lens: 0.6
  field_size: 200
  columns:
    ra: RA
    dec: DEC
    e1: E1
    e2: E2
  model:
    sampler:
      nlive: 100
clusters:
- name: sim00
  catalogue: sim00.fits
  centre:
    ra: 97.60841213424034
    dec: -25.38591793153691
  peaks:
    main:
      ra: 97.60841213424034
      dec: -25.38591793153691
    sub1:
      ra: 97.60149109683034
      dec: -25.368034114929028
- name: sim01
  catalogue: sim01.fits
  centre:
    ra: 197.16772385074034
    dec: 54.97541770816335
  peaks:
    main:
      ra: 197.16772385074034
      dec: 54.97541770816335
    sub1:
      ra: 197.1461007080362
      dec: 54.96767881892654
- name: sim02
  catalogue: sim02.fits
  centre:
    ra: 168.15047641624815
    dec: -10.746238525270988
  peaks:
    main:
      ra: 168.15047641624815
      dec: -10.746238525270988
    sub1:
      ra: 168.16617599356707
      dec: -10.75230623045965
- name: sim03
  catalogue: sim03.fits
  centre:
    ra: 320.7963400438865
    dec: -30.13968524164194
  peaks:
    main:
      ra: 320.7963400438865
      dec: -30.13968524164194
    sub1:
      ra: 320.79060090466396
      dec: -30.150319881941787
- name: sim04
  catalogue: sim04.fits
  centre:
    ra: 135.9763647674623
    dec: -20.581618648099827
  peaks:
    main:
      ra: 135.9763647674623
      dec: -20.581618648099827
    sub1:
      ra: 135.97486797080288
      dec: -20.568266352596023
- name: sim05
  catalogue: sim05.fits
  centre:
    ra: 165.02987825525608
    dec: -28.23230660618528
  peaks:
    main:
      ra: 165.02987825525608
      dec: -28.23230660618528
    sub1:
      ra: 165.0168339492933
      dec: -28.21799543458147
- name: sim06
  catalogue: sim06.fits
  centre:
    ra: 196.44884718512697
    dec: -18.287124183025835
  peaks:
    main:
      ra: 196.44884718512697
      dec: -18.287124183025835
    sub1:
      ra: 196.43211600688804
      dec: -18.29699887025009
- name: sim07
  catalogue: sim07.fits
  centre:
    ra: 198.98366613699716
    dec: 19.268315718682935
  peaks:
    main:
      ra: 198.98366613699716
      dec: 19.268315718682935
    sub1:
      ra: 198.97047725351038
      dec: 19.27829463978364
- name: sim08
  catalogue: sim08.fits
  centre:
    ra: 4.494782005871243
    dec: -42.9397995393162
  peaks:
    main:
      ra: 4.494782005871243
      dec: -42.9397995393162
    sub1:
      ra: 4.510613828451831
      dec: -42.955304188774754
- name: sim09
  catalogue: sim09.fits
  centre:
    ra: 9.00862329376698
    dec: -16.889055692513807
  peaks:
    main:
      ra: 9.00862329376698
      dec: -16.889055692513807
    sub1:
      ra: 9.023682969811265
      dec: -16.8931909667799
- name: sim10
  catalogue: sim10.fits
  centre:
    ra: 180.16181692270916
    dec: 1.29040459811086
  peaks:
    main:
      ra: 180.16181692270916
      dec: 1.29040459811086
    sub1:
      ra: 180.1495986648689
      dec: 1.2782709327512831
- name: sim11
  catalogue: sim11.fits
  centre:
    ra: 253.85934472394968
    dec: 46.871149388927094
  peaks:
    main:
      ra: 253.85934472394968
      dec: 46.871149388927094
    sub1:
      ra: 253.84965206706062
      dec: 46.85446120072771
- name: sim12
  catalogue: sim12.fits
  centre:
    ra: 111.89851221194411
    dec: -2.2819287117715605
  peaks:
    main:
      ra: 111.89851221194411
      dec: -2.2819287117715605
    sub1:
      ra: 111.90677513671562
      dec: -2.2992255458303954
- name: sim13
  catalogue: sim13.fits
  centre:
    ra: 285.8788955164685
    dec: 19.546200734715306
  peaks:
    main:
      ra: 285.8788955164685
      dec: 19.546200734715306
    sub1:
      ra: 285.88376994450294
      dec: 19.52738470963049
- name: sim14
  catalogue: sim14.fits
  centre:
    ra: 215.67502044617848
    dec: 27.27268835965582
  peaks:
    main:
      ra: 215.67502044617848
      dec: 27.27268835965582
    sub1:
      ra: 215.65638294626334
      dec: 27.270280817899927
- name: sim15
  catalogue: sim15.fits
  centre:
    ra: 235.0504548457685
    dec: -40.64312379618623
  peaks:
    main:
      ra: 235.0504548457685
      dec: -40.64312379618623
    sub1:
      ra: 235.02655046375565
      dec: -40.63749449540389
- name: sim16
  catalogue: sim16.fits
  centre:
    ra: 289.2591574146395
    dec: -37.30950541050969
  peaks:
    main:
      ra: 289.2591574146395
      dec: -37.30950541050969
    sub1:
      ra: 289.2781203691295
      dec: -37.31377526310026
- name: sim17
  catalogue: sim17.fits
  centre:
    ra: 187.73131820228093
    dec: -18.89583704140743
  peaks:
    main:
      ra: 187.73131820228093
      dec: -18.89583704140743
    sub1:
      ra: 187.72493921870816
      dec: -18.910204771010612
- name: sim18
  catalogue: sim18.fits
  centre:
    ra: 226.64707746466036
    dec: -1.7359673545830128
  peaks:
    main:
      ra: 226.64707746466036
      dec: -1.7359673545830128
    sub1:
      ra: 226.65466582887947
      dec: -1.7204115766693688
- name: sim19
  catalogue: sim19.fits
  centre:
    ra: 328.516308329679
    dec: -15.325586794279767
  peaks:
    main:
      ra: 328.516308329679
      dec: -15.325586794279767
    sub1:
      ra: 328.5184212828961
      dec: -15.308102033270341
- name: sim20
  catalogue: sim20.fits
  centre:
    ra: 319.88660269877187
    dec: 55.341386595309004
  peaks:
    main:
      ra: 319.88660269877187
      dec: 55.341386595309004
    sub1:
      ra: 319.86376407682434
      dec: 55.33933447235176
- name: sim21
  catalogue: sim21.fits
  centre:
    ra: 58.13159625905131
    dec: 21.14230701783142
  peaks:
    main:
      ra: 58.13159625905131
      dec: 21.14230701783142
    sub1:
      ra: 58.15163722614627
      dec: 21.144521984706913
- name: sim22
  catalogue: sim22.fits
  centre:
    ra: 194.75772442007406
    dec: 28.92902441464784
  peaks:
    main:
      ra: 194.75772442007406
      dec: 28.92902441464784
    sub1:
      ra: 194.73832043190023
      dec: 28.929271771433836
- name: sim23
  catalogue: sim23.fits
  centre:
    ra: 135.7630544436663
    dec: 27.60863560957656
  peaks:
    main:
      ra: 135.7630544436663
      dec: 27.60863560957656
    sub1:
      ra: 135.74959926974338
      dec: 27.610122820556334
- name: sim24
  catalogue: sim24.fits
  centre:
    ra: 73.4401529321754
    dec: 22.322334439215368
  peaks:
    main:
      ra: 73.4401529321754
      dec: 22.322334439215368
    sub1:
      ra: 73.43602327130371
      dec: 22.339416794580636
- name: sim25
  catalogue: sim25.fits
  centre:
    ra: 169.83317967331277
    dec: -38.92782834673948
  peaks:
    main:
      ra: 169.83317967331277
      dec: -38.92782834673948
    sub1:
      ra: 169.85608358021884
      dec: -38.92136425620558
- name: sim26
  catalogue: sim26.fits
  centre:
    ra: 288.4474096588786
    dec: 0.46275221191186205
  peaks:
    main:
      ra: 288.4474096588786
      dec: 0.46275221191186205
    sub1:
      ra: 288.4601800866293
      dec: 0.46579068180513844
- name: sim27
  catalogue: sim27.fits
  centre:
    ra: 278.1861591334385
    dec: -18.83933219391104
  peaks:
    main:
      ra: 278.1861591334385
      dec: -18.83933219391104
    sub1:
      ra: 278.1686976593967
      dec: -18.836850438592304
- name: sim28
  catalogue: sim28.fits
  centre:
    ra: 149.62541637365211
    dec: -62.9586674274925
  peaks:
    main:
      ra: 149.62541637365211
      dec: -62.9586674274925
    sub1:
      ra: 149.62617956011297
      dec: -62.94202475991151
- name: sim29
  catalogue: sim29.fits
  centre:
    ra: 147.78052690221213
    dec: 55.50526275313697
  peaks:
    main:
      ra: 147.78052690221213
      dec: 55.50526275313697
    sub1:
      ra: 147.75248778817954
      dec: 55.50230833142017
