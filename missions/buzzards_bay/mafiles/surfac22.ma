behavior_name=surface
# surfac22.ma - the waypoint list is done (heading idle): end the mission at the surface
<start:b_arg>
    b_arg: start_when(enum)       3     # heading idle
    b_arg: end_action(enum)       0     # quit: mission completes normally
    b_arg: gps_wait_time(s)     300
<end:b_arg>
