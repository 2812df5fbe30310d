behavior_name=goto_list
# goto_l20.ma - a ~1.5 km triangle in Buzzards Bay, once through the list
<start:b_arg>
    b_arg: num_legs_to_run(nodim)   -2    # once through, finish at the last waypoint
    b_arg: start_when(enum)          0
    b_arg: list_stop_when(enum)      7    # within list_when_wpt_dist
    b_arg: list_when_wpt_dist(m)    40
    b_arg: initial_wpt(enum)         0
    b_arg: num_waypoints(nodim)      3
<end:b_arg>
<start:waypoints>
-7041.6877  4133.3483    # A, 1.3 km N of the start
-7040.8246  4133.2402    # B, 1.2 km E of A
-7040.9686  4132.4839    # C, 1.4 km S of B
<end:waypoints>
