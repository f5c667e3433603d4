"""The cable models themselves: the paper's mass-spring cable (Section 4), the MuJoCo capsule
chain's MJCF and statics, and the discrete elastica the planners reason with."""
