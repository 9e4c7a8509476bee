"""Bodies: simulated worlds.  Only this package may import a simulator or assume a robot."""
