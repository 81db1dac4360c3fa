"""motion stage (paper section 5): stance FSM (`stance`), style features (`features`), pose
optimisation (`pose`, assembled in `lower_body`) and balance strategy (`balance`), with the
character's leg geometry as explicit input (`geometry`)."""
