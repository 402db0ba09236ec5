"""metanav.agent"""
