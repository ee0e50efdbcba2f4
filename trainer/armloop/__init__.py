"""armloop host side: the armloop command, orchestration, metrics and tools."""
