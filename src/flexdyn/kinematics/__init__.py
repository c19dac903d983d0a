"""flexdyn.kinematics"""
