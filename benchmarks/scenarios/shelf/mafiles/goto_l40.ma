behavior_name=goto_list
# goto_l40.ma - two waypoints across the shelf's slope, 8.5 km apart, looped forever
<start:b_arg>
    b_arg: num_legs_to_run(nodim)   -1    # loop forever
    b_arg: start_when(enum)          0
    b_arg: list_stop_when(enum)      7    # within list_when_wpt_dist
    b_arg: list_when_wpt_dist(m)   100
    b_arg: initial_wpt(enum)         0
    b_arg: num_waypoints(nodim)      2
<end:b_arg>
<start:waypoints>
-7035.1419  4104.6205    # A, 3 km N and 3 km W of the start, ~39 m of water
-7030.8598  4101.3788    # B, 3 km S and 3 km E of the start, ~41 m
<end:waypoints>
