"""flexdyn.nonlinear"""
