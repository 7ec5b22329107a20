"""Strategy 1's distribution of a known load between the two arms."""
