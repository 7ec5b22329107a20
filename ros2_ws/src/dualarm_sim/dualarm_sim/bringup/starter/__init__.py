"""The starter: the whole cell started, run through one scenario, stopped and reported."""
