"""flight/blocks"""
