"""flexdyn.post"""
