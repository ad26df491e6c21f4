"""sctmot.eval"""
