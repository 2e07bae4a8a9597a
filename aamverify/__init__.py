"""aamverify: proofs, simulation and search for traffic coordination in low-altitude airspace."""

__version__ = "0.1.0"
