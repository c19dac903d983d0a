"""flexdyn.model"""
