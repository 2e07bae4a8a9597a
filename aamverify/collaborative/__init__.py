"""Collaborative cell allocation: the negotiated protocol, its executable semantics and provers."""
