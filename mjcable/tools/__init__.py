"""Tools around the suite: the exported and viewed MJCF scene, off-screen video, speed
benchmarks."""
