"""icsi-pipette."""
