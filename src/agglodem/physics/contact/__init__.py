"""physics/contact"""
