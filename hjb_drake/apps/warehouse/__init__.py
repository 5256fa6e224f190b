"""Warehousing (paper section VI): scene models, the conveyor and the
simulated eye-to-hand camera's configuration."""
