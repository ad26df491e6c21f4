"""sctmot.sim"""
