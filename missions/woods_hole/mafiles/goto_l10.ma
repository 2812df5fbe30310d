behavior_name=goto_list
# goto_l10.ma - a ~2 km triangle in Vineyard Sound, once through the list
<start:b_arg>
    b_arg: num_legs_to_run(nodim)   -2    # once through, finish at the last waypoint
    b_arg: start_when(enum)          0
    b_arg: list_stop_when(enum)      7    # within list_when_wpt_dist
    b_arg: list_when_wpt_dist(m)    50
    b_arg: initial_wpt(enum)         0
    b_arg: num_waypoints(nodim)      3
<end:b_arg>
<start:waypoints>
-7040.5000  4130.6000    # A, 0.9 km SE of the start
-7039.8000  4131.5000    # B
-7041.0000  4131.6000    # C
<end:waypoints>
