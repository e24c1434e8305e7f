"""setups"""
