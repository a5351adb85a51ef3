"""Tools that drive the suite from outside (a flight-software rig)."""
