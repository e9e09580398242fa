"""The vehicle: JSBSim set-up, identification, and the identified energy-state model."""
