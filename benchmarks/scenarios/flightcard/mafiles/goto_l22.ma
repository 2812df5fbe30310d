behavior_name=goto_list
<start:b_arg>
    b_arg: num_legs_to_run(nodim)   -1    # loop forever
    b_arg: list_stop_when(enum)      7
    b_arg: list_when_wpt_dist(m)   500
    b_arg: initial_wpt(enum)        -2    # closest
    b_arg: num_waypoints(nodim)      2
<end:b_arg>
<start:waypoints>
-7036.0000  3951.0000    # north-east of the start, ~5 km
-7039.0000  3948.0000    # south-west
<end:waypoints>
