"""sctmot.train"""
