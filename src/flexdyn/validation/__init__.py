"""flexdyn.validation"""
