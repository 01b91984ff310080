"""interfaces/messages"""
