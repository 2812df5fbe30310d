behavior_name=yo
# yo20.ma - 2 m to 11 m in 13-16 m of water, turn 3 m off the bottom, pitch servo +-26 deg
<start:b_arg>
    b_arg: start_when(enum)            2     # pitch idle (after prepare_to_dive)
    b_arg: num_half_cycles_to_do(nodim) -1   # forever
    b_arg: d_target_depth(m)          11
    b_arg: d_target_altitude(m)        3
    b_arg: d_use_pitch(enum)           3     # servo
    b_arg: d_pitch_value(X)       -0.4538
    b_arg: d_use_bpump(enum)           2
    b_arg: d_bpump_value(X)         -226
    b_arg: c_target_depth(m)           2
    b_arg: c_target_altitude(m)       -1
    b_arg: c_use_pitch(enum)           3
    b_arg: c_pitch_value(X)        0.4538
    b_arg: c_use_bpump(enum)           2
    b_arg: c_bpump_value(X)          226
    b_arg: end_action(enum)            2
<end:b_arg>
