"""flexdyn.rigid"""
