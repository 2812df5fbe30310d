behavior_name=surface
# surfac41.ma - come up at every waypoint
<start:b_arg>
    b_arg: start_when(enum)       8     # hit a waypoint
    b_arg: end_action(enum)       1
    b_arg: gps_wait_time(s)     300
    b_arg: keystroke_wait_time(sec) 60
<end:b_arg>
