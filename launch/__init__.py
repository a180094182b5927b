"""Composing a run: load, the launcher and a host's share of a multi-host run, hosts, the process group and its supervision, security, access."""
