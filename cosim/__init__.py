"""Command line and co-simulation master (the only layer that talks to FMUs)."""
