"""The plain-data core: tasks, planar geometry, the paper's metrics (eqs. 8-10), Algorithm 1's
profiles and the workspace the arms reach. No simulation, no plotting."""
