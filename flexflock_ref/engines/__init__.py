"""The simulation engines, one module each; the protocol in :mod:`.base`, the table of engines in :mod:`.table`."""
