"""Generated equations of motion (see truck_crane.derivation)."""
