"""metanav.reflection"""
