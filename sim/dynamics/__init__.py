"""sim/dynamics"""
