"""hexrotor_bringup: the node set, launch files, the `hexrotor` command, flight sessions and offline analysis."""
