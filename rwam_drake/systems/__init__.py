"""Drake LeafSystems: the whole-body layer, the scripted experts, the camera recorder (and, later,
the Rolling-WAM policy and the SONIC-style decoder)."""
