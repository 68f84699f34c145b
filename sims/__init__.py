"""Simulators: kinematic dry-run simulator of the vine robot (later issue)."""
