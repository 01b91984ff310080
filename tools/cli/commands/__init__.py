"""The epg sub-commands, one module each (discovered by tools.cli)."""
