behavior_name=yo
<start:b_arg>
    b_arg: start_when(enum)            2
    b_arg: num_half_cycles_to_do(nodim) 20   # ten yos between surfacings
    b_arg: d_target_depth(m)          60   # below the bottom: the altimeter turns it
    b_arg: d_target_altitude(m)        5
    b_arg: d_use_pitch(enum)           3
    b_arg: d_pitch_value(X)       -0.4538
    b_arg: d_use_bpump(enum)           2
    b_arg: d_bpump_value(X)         -260
    b_arg: d_stop_when_hover_for(sec)  180
    b_arg: c_target_depth(m)           4
    b_arg: c_use_pitch(enum)           3
    b_arg: c_pitch_value(X)        0.4538
    b_arg: c_use_bpump(enum)           2
    b_arg: c_bpump_value(X)          260
    b_arg: c_stop_when_hover_for(sec)  180
    b_arg: end_action(enum)            2
<end:b_arg>
