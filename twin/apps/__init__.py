"""What users start: the command line, the web viewer and the off-screen renderer."""
