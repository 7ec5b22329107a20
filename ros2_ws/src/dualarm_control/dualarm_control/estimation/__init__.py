"""Load estimation, Section 2 of the seed paper (Eqs. 1-22): L from the two wrists."""
