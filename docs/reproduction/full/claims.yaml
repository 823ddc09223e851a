- id: corridor_narrow_speed
  chapter: 2
  source: Sec 2.3, Fig 2.9
  statement: the cruise speed drops to about 1 m/s in the narrow part of the corridor
  item: corridor
  thesis: 1.0
  ours: 0.9724717366264021
  unit: m/s
  verdict: holds
  rule: holds if |ours - 1| <= 0.25; partly if <= 0.5; does not hold otherwise
- id: narrow_corridor_speed
  chapter: 2
  source: Sec 2.3, Fig 2.11
  statement: in the narrow corridor too the speed drops to about 1 m/s
  item: corridor
  thesis: 1.0
  ours: 0.9517171490969981
  unit: m/s
  verdict: holds
  rule: holds if |ours - 1| <= 0.25; partly if <= 0.5; does not hold otherwise
- id: direction_correction_faster
  chapter: 2
  source: Sec 2.3, Fig 2.11
  statement: the motion-direction correction keeps a higher speed in the narrow part
    than lateral control alone (gain, m/s; holds from 5 % of the ~1 m/s narrow speed)
  item: corridor
  thesis: 0.0
  ours: 0.006874958786358465
  unit: m/s
  verdict: partly
  rule: 'the thesis gives no number: holds if ours >= 0.05; partly if ours > 0; does
    not hold otherwise'
- id: depth_lowers_rpe
  chapter: 3
  source: Table 3.1
  statement: depth lowers the RPE against RGB only by about 75 %
  item: slam_tables
  thesis: 75.0
  ours: 90.00406526381222
  unit: '%'
  verdict: holds
  rule: holds if ours >= 60 (thesis 75 - 15); partly if ours > 0; does not hold otherwise
- id: every_frame_scale_lowers_ate
  chapter: 3
  source: Table 3.2
  statement: estimating the scale at every frame lowers the ATE against the first
    frame only by about 30 %
  item: slam_tables
  thesis: 30.0
  ours: 49.96300977649012
  unit: '%'
  verdict: holds
  rule: holds if ours >= 20 (thesis 30 - 10); partly if ours > 0; does not hold otherwise
- id: ate_magnitude
  chapter: 3
  source: Table 3.2
  statement: RGB+Depth ATE of a few centimetres (thesis mean over its 7 sequences)
  item: slam_tables
  thesis: 0.024219
  ours: 0.008864537396375416
  unit: m
  verdict: holds
  rule: holds if ours <= 0.024219 (1 x thesis); partly if <= 0.048438 (2 x); does
    not hold above
- id: cooperative_continuous_depth
  chapter: 3
  source: Table 3.3
  statement: with two vehicles, continuous depth lowers the ATE against depth at the
    first frame by about 20 %
  item: cooperative
  thesis: 20.0
  ours: 91.41549275381239
  unit: '%'
  verdict: holds
  rule: holds if ours >= 10 (thesis 20 - 10); partly if ours > 0; does not hold otherwise
- id: cooperative_ate
  chapter: 3
  source: Table 3.3
  statement: average ATE of both vehicles about 0.07 m
  item: cooperative
  thesis: 0.07
  ours: 0.003148665050784976
  unit: m
  verdict: holds
  rule: holds if ours <= 0.07 (1 x thesis); partly if <= 0.14 (2 x); does not hold
    above
- id: real_kinect_ate
  chapter: 3
  source: Table 3.2 (real data)
  statement: on a real hand-held Kinect sequence (7-Scenes), ATE of the magnitude
    of Table 3.2
  item: slam_7scenes
  thesis: 0.024219
  ours: 0.0406883579854254
  unit: m
  verdict: partly
  rule: holds if ours <= 0.024219 (1 x thesis); partly if <= 0.048438 (2 x); does
    not hold above
- id: room_planning_time_test1
  chapter: 3
  source: Table 3.5
  statement: planning time T_p of Test 1 (mean, s)
  item: table3_5
  thesis: 0.075
  ours: 0.013020298299989009
  unit: s
  verdict: holds
  rule: holds if ours <= 0.075 (1 x thesis); partly if <= 0.15 (2 x); does not hold
    above
- id: room_replanning_time_test1
  chapter: 3
  source: Table 3.5
  statement: replanning time T_r of Test 1 (mean, s)
  item: table3_5
  thesis: 0.614
  ours: 0.12898680729999795
  unit: s
  verdict: holds
  rule: holds if ours <= 0.614 (1 x thesis); partly if <= 1.228 (2 x); does not hold
    above
- id: room_planning_time_test2
  chapter: 3
  source: Table 3.5
  statement: planning time T_p of Test 2 (mean, s)
  item: table3_5
  thesis: 0.017
  ours: 0.013907580099930783
  unit: s
  verdict: holds
  rule: holds if ours <= 0.017 (1 x thesis); partly if <= 0.034 (2 x); does not hold
    above
- id: room_replanning_time_test2
  chapter: 3
  source: Table 3.5
  statement: replanning time T_r of Test 2 (mean, s)
  item: table3_5
  thesis: 0.067
  ours: 0.07346287640020818
  unit: s
  verdict: partly
  rule: holds if ours <= 0.067 (1 x thesis); partly if <= 0.134 (2 x); does not hold
    above
- id: wide_planning_time
  chapter: 3
  source: Table 3.6
  statement: planning time T_p in the 100 m world, low complexity (mean of LL and
    LH, s)
  item: table3_6
  thesis: 0.3
  ours: 0.021176814299997203
  unit: s
  verdict: holds
  rule: holds if ours <= 0.3 (1 x thesis); partly if <= 0.6 (2 x); does not hold above
- id: wide_replanning_time
  chapter: 3
  source: Table 3.6
  statement: replanning time T_r in the 100 m world, low complexity (mean of LL and
    LH, s)
  item: table3_6
  thesis: 0.095
  ours: 0.22001918684984503
  unit: s
  verdict: does not hold
  rule: holds if ours <= 0.095 (1 x thesis); partly if <= 0.19 (2 x); does not hold
    above
- id: short_visibility_more_replans
  chapter: 3
  source: Table 3.6
  statement: 'short visibility causes more replanning episodes: N_r(LL) - N_r(LH)'
  item: table3_6
  thesis: 0.6000000000000001
  ours: 0.8999999999999986
  unit: replans
  verdict: holds
  rule: holds if ours >= 0.3 (thesis 0.6 - 0.3); partly if ours > 0; does not hold
    otherwise
- id: pareto_beats_vision_sync
  chapter: 4
  source: Table 4.1
  statement: Pareto fusion lowers the vision-only error norm (synchronous, mean over
    the laws, %)
  item: fusion_sync
  thesis: 15.36253353071565
  ours: -2.039339170501564
  unit: '%'
  verdict: does not hold
  rule: holds if ours >= 10.3625 (thesis 15.3625 - 5); partly if ours > 0; does not
    hold otherwise
- id: pareto_beats_vision_async
  chapter: 4
  source: Table 4.2
  statement: Pareto fusion lowers the vision-only error norm (asynchronous, mean over
    the laws, %)
  item: fusion_async
  thesis: 29.772862081910063
  ours: 2.0508827150490294
  unit: '%'
  verdict: partly
  rule: holds if ours >= 19.7729 (thesis 29.7729 - 10); partly if ours > 0; does not
    hold otherwise
- id: pareto_beats_sckf
  chapter: 4
  source: Table 4.3
  statement: Pareto fusion beats the SC-KF by about 30 % (asynchronous, mean over
    the laws)
  item: fusion_async
  thesis: 30.0
  ours: -11.866413467784254
  unit: '%'
  verdict: does not hold
  rule: holds if ours >= 20 (thesis 30 - 10); partly if ours > 0; does not hold otherwise
- id: pareto_step_time
  chapter: 4
  source: Table 4.4
  statement: Pareto step time 1.6 ms (Intel Core i7)
  item: fusion_async
  thesis: 1.6
  ours: 0.6716620000020157
  unit: ms
  verdict: holds
  rule: holds if ours <= 1.6 (1 x thesis); partly if <= 3.2 (2 x); does not hold above
- id: sckf_step_time
  chapter: 4
  source: Table 4.4
  statement: SC-KF step time 0.18 ms (Intel Core i7)
  item: fusion_async
  thesis: 0.18
  ours: 0.6389814999891996
  unit: ms
  verdict: does not hold
  rule: holds if ours <= 0.18 (1 x thesis); partly if <= 0.36 (2 x); does not hold
    above
- id: pareto_sckf_time_ratio
  chapter: 4
  source: Table 4.4
  statement: Pareto is about 9 times slower than the SC-KF (1.6 ms / 0.18 ms)
  item: fusion_async
  thesis: 8.88888888888889
  ours: 1.0511446732235104
  unit: x
  verdict: does not hold
  rule: holds if ours is within x2 of 8.88889; partly within x4; does not hold otherwise
