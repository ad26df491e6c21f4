"""sctmot.viz"""
