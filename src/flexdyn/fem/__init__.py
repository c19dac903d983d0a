"""flexdyn.fem"""
