behavior_name=goto_list
<start:b_arg>
    b_arg: num_waypoints(nodim)      3    # WARN line 3: only 2 listed
    b_arg: initial_wpt(enum)         0
<end:b_arg>
<start:waypoints>
-7040.5000  4130.6000
-7075.0000  4131.5000    # BAD line 8: 75 minutes
# -7041.0000  4131.6000  commented out
-7041.0000  4131.6000 | stray note after the waypoint is fine
<end:waypoints>
