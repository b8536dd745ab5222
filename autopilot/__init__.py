"""dualduct autopilot: the companion-computer controller for the dual-duct tilting-fan VTOL."""

__version__ = "0.1.0"
