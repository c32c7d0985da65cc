"""The simulation engines (one module each; the protocol and the table: see flexflock_ref.simulate)."""
