"""The asset library: procedural targets (cabinets, tables) and occluders, and loaders of real folders."""
