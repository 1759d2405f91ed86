"""What every layer may use: strict config models, errors, safe file reading and writing,
MuJoCo callback plumbing and the mjData pointers of the compiled path."""
