behavior_name=surface
<start:b_arg>
    b_arg: start_when(enum)       2     # pitch idle: the yo above finished its dive and climb
    b_arg: end_action(enum)       1
    b_arg: gps_wait_time(s)     300
    b_arg: keystroke_wait_time(sec) 60
<end:b_arg>
