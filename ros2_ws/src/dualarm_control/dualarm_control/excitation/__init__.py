"""The Fourier excitation's design: a leader path whose load regressor identifies L fast."""
