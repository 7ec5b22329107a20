"""The nodes' code run offline over a recorded bag."""
