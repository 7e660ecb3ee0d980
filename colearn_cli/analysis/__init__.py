"""The analysis side: tidy CSV export and its codebook, the report's figures and R1-R5 indicators."""
