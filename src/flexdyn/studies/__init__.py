"""flexdyn.studies"""
