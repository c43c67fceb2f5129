"""drake_aerial: 6D pose tracking of an aerial manipulator from differential flatness, on Drake."""
