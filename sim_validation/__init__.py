"""Flights, measurement, recordings and the command line of the cruise-dash harness."""
