"""sctmot.motion"""
