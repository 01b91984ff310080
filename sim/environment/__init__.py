"""sim/environment"""
