"""sim/forces"""
