behavior_name=surface
# surfac40.ma - come up every 2 h of underwater time
<start:b_arg>
    b_arg: start_when(enum)       6     # when_secs since the last surfacing ended
    b_arg: when_secs(sec)      7200
    b_arg: end_action(enum)       1     # dialog, resume on timeout
    b_arg: gps_wait_time(s)     300
    b_arg: keystroke_wait_time(sec) 60
    b_arg: c_use_pitch(enum)      3
    b_arg: c_pitch_value(X)  0.4538
<end:b_arg>
