behavior_name=yo
# yo40.ma - from ~4 m down to the bottom's altitude target in 35-45 m of water: the depth target lies
# below the seafloor, so every dive is turned by the altimeter (d_target_altitude)
<start:b_arg>
    b_arg: start_when(enum)            2     # pitch idle (after prepare_to_dive)
    b_arg: num_half_cycles_to_do(nodim) -1   # forever
    b_arg: d_target_depth(m)          60
    b_arg: d_target_altitude(m)        4     # turns 3-4 m off the bottom (pump reversal)
    b_arg: d_use_pitch(enum)           3     # servo
    b_arg: d_pitch_value(X)       -0.4538    # -26 deg
    b_arg: d_use_bpump(enum)           2
    b_arg: d_bpump_value(X)         -220
    b_arg: c_target_depth(m)           6     # turns at ~4 m (the climb overshoots ~2 m)
    b_arg: c_target_altitude(m)       -1
    b_arg: c_use_pitch(enum)           3
    b_arg: c_pitch_value(X)        0.4538
    b_arg: c_use_bpump(enum)           2
    b_arg: c_bpump_value(X)          220
    b_arg: end_action(enum)            2     # resume
<end:b_arg>
