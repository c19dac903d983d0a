"""flexdyn.ked"""
