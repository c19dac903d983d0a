"""flexdyn.cli"""
