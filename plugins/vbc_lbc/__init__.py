"""Light-based communication (LBC): LVU <-> LED pulse bursts. See docs/protocol-lbc.md."""
