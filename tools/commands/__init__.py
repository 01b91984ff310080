"""tools/commands"""
