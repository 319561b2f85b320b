<?xml version="1.0" encoding="UTF-8"?>
<additional>
    <route id="loop_0" edges="e0 e1 e2 e3 e4 e5 e6 e7 e8 e9 e10 e11 e12 e13 e14 e15 e16 e17 e18 e19 e20 e21 e22 e23 e24"/>
    <route id="loop_1" edges="e1 e2 e3 e4 e5 e6 e7 e8 e9 e10 e11 e12 e13 e14 e15 e16 e17 e18 e19 e20 e21 e22 e23 e24 e0"/>
    <route id="loop_2" edges="e2 e3 e4 e5 e6 e7 e8 e9 e10 e11 e12 e13 e14 e15 e16 e17 e18 e19 e20 e21 e22 e23 e24 e0 e1"/>
    <route id="loop_3" edges="e3 e4 e5 e6 e7 e8 e9 e10 e11 e12 e13 e14 e15 e16 e17 e18 e19 e20 e21 e22 e23 e24 e0 e1 e2"/>
    <route id="loop_4" edges="e4 e5 e6 e7 e8 e9 e10 e11 e12 e13 e14 e15 e16 e17 e18 e19 e20 e21 e22 e23 e24 e0 e1 e2 e3"/>
    <route id="loop_5" edges="e5 e6 e7 e8 e9 e10 e11 e12 e13 e14 e15 e16 e17 e18 e19 e20 e21 e22 e23 e24 e0 e1 e2 e3 e4"/>
    <route id="loop_6" edges="e6 e7 e8 e9 e10 e11 e12 e13 e14 e15 e16 e17 e18 e19 e20 e21 e22 e23 e24 e0 e1 e2 e3 e4 e5"/>
    <route id="loop_7" edges="e7 e8 e9 e10 e11 e12 e13 e14 e15 e16 e17 e18 e19 e20 e21 e22 e23 e24 e0 e1 e2 e3 e4 e5 e6"/>
    <route id="loop_8" edges="e8 e9 e10 e11 e12 e13 e14 e15 e16 e17 e18 e19 e20 e21 e22 e23 e24 e0 e1 e2 e3 e4 e5 e6 e7"/>
    <route id="loop_9" edges="e9 e10 e11 e12 e13 e14 e15 e16 e17 e18 e19 e20 e21 e22 e23 e24 e0 e1 e2 e3 e4 e5 e6 e7 e8"/>
    <route id="loop_10" edges="e10 e11 e12 e13 e14 e15 e16 e17 e18 e19 e20 e21 e22 e23 e24 e0 e1 e2 e3 e4 e5 e6 e7 e8 e9"/>
    <route id="loop_11" edges="e11 e12 e13 e14 e15 e16 e17 e18 e19 e20 e21 e22 e23 e24 e0 e1 e2 e3 e4 e5 e6 e7 e8 e9 e10"/>
    <route id="loop_12" edges="e12 e13 e14 e15 e16 e17 e18 e19 e20 e21 e22 e23 e24 e0 e1 e2 e3 e4 e5 e6 e7 e8 e9 e10 e11"/>
    <route id="loop_13" edges="e13 e14 e15 e16 e17 e18 e19 e20 e21 e22 e23 e24 e0 e1 e2 e3 e4 e5 e6 e7 e8 e9 e10 e11 e12"/>
    <route id="loop_14" edges="e14 e15 e16 e17 e18 e19 e20 e21 e22 e23 e24 e0 e1 e2 e3 e4 e5 e6 e7 e8 e9 e10 e11 e12 e13"/>
    <route id="loop_15" edges="e15 e16 e17 e18 e19 e20 e21 e22 e23 e24 e0 e1 e2 e3 e4 e5 e6 e7 e8 e9 e10 e11 e12 e13 e14"/>
    <route id="loop_16" edges="e16 e17 e18 e19 e20 e21 e22 e23 e24 e0 e1 e2 e3 e4 e5 e6 e7 e8 e9 e10 e11 e12 e13 e14 e15"/>
    <route id="loop_17" edges="e17 e18 e19 e20 e21 e22 e23 e24 e0 e1 e2 e3 e4 e5 e6 e7 e8 e9 e10 e11 e12 e13 e14 e15 e16"/>
    <route id="loop_18" edges="e18 e19 e20 e21 e22 e23 e24 e0 e1 e2 e3 e4 e5 e6 e7 e8 e9 e10 e11 e12 e13 e14 e15 e16 e17"/>
    <route id="loop_19" edges="e19 e20 e21 e22 e23 e24 e0 e1 e2 e3 e4 e5 e6 e7 e8 e9 e10 e11 e12 e13 e14 e15 e16 e17 e18"/>
    <route id="loop_20" edges="e20 e21 e22 e23 e24 e0 e1 e2 e3 e4 e5 e6 e7 e8 e9 e10 e11 e12 e13 e14 e15 e16 e17 e18 e19"/>
    <route id="loop_21" edges="e21 e22 e23 e24 e0 e1 e2 e3 e4 e5 e6 e7 e8 e9 e10 e11 e12 e13 e14 e15 e16 e17 e18 e19 e20"/>
    <route id="loop_22" edges="e22 e23 e24 e0 e1 e2 e3 e4 e5 e6 e7 e8 e9 e10 e11 e12 e13 e14 e15 e16 e17 e18 e19 e20 e21"/>
    <route id="loop_23" edges="e23 e24 e0 e1 e2 e3 e4 e5 e6 e7 e8 e9 e10 e11 e12 e13 e14 e15 e16 e17 e18 e19 e20 e21 e22"/>
    <route id="loop_24" edges="e24 e0 e1 e2 e3 e4 e5 e6 e7 e8 e9 e10 e11 e12 e13 e14 e15 e16 e17 e18 e19 e20 e21 e22 e23"/>
    <rerouter id="rr_0" edges="e0">
        <interval begin="0" end="1e9">
            <routeProbReroute id="loop_0" probability="1"/>
        </interval>
    </rerouter>
    <rerouter id="rr_1" edges="e1">
        <interval begin="0" end="1e9">
            <routeProbReroute id="loop_1" probability="1"/>
        </interval>
    </rerouter>
    <rerouter id="rr_2" edges="e2">
        <interval begin="0" end="1e9">
            <routeProbReroute id="loop_2" probability="1"/>
        </interval>
    </rerouter>
    <rerouter id="rr_3" edges="e3">
        <interval begin="0" end="1e9">
            <routeProbReroute id="loop_3" probability="1"/>
        </interval>
    </rerouter>
    <rerouter id="rr_4" edges="e4">
        <interval begin="0" end="1e9">
            <routeProbReroute id="loop_4" probability="1"/>
        </interval>
    </rerouter>
    <rerouter id="rr_5" edges="e5">
        <interval begin="0" end="1e9">
            <routeProbReroute id="loop_5" probability="1"/>
        </interval>
    </rerouter>
    <rerouter id="rr_6" edges="e6">
        <interval begin="0" end="1e9">
            <routeProbReroute id="loop_6" probability="1"/>
        </interval>
    </rerouter>
    <rerouter id="rr_7" edges="e7">
        <interval begin="0" end="1e9">
            <routeProbReroute id="loop_7" probability="1"/>
        </interval>
    </rerouter>
    <rerouter id="rr_8" edges="e8">
        <interval begin="0" end="1e9">
            <routeProbReroute id="loop_8" probability="1"/>
        </interval>
    </rerouter>
    <rerouter id="rr_9" edges="e9">
        <interval begin="0" end="1e9">
            <routeProbReroute id="loop_9" probability="1"/>
        </interval>
    </rerouter>
    <rerouter id="rr_10" edges="e10">
        <interval begin="0" end="1e9">
            <routeProbReroute id="loop_10" probability="1"/>
        </interval>
    </rerouter>
    <rerouter id="rr_11" edges="e11">
        <interval begin="0" end="1e9">
            <routeProbReroute id="loop_11" probability="1"/>
        </interval>
    </rerouter>
    <rerouter id="rr_12" edges="e12">
        <interval begin="0" end="1e9">
            <routeProbReroute id="loop_12" probability="1"/>
        </interval>
    </rerouter>
    <rerouter id="rr_13" edges="e13">
        <interval begin="0" end="1e9">
            <routeProbReroute id="loop_13" probability="1"/>
        </interval>
    </rerouter>
    <rerouter id="rr_14" edges="e14">
        <interval begin="0" end="1e9">
            <routeProbReroute id="loop_14" probability="1"/>
        </interval>
    </rerouter>
    <rerouter id="rr_15" edges="e15">
        <interval begin="0" end="1e9">
            <routeProbReroute id="loop_15" probability="1"/>
        </interval>
    </rerouter>
    <rerouter id="rr_16" edges="e16">
        <interval begin="0" end="1e9">
            <routeProbReroute id="loop_16" probability="1"/>
        </interval>
    </rerouter>
    <rerouter id="rr_17" edges="e17">
        <interval begin="0" end="1e9">
            <routeProbReroute id="loop_17" probability="1"/>
        </interval>
    </rerouter>
    <rerouter id="rr_18" edges="e18">
        <interval begin="0" end="1e9">
            <routeProbReroute id="loop_18" probability="1"/>
        </interval>
    </rerouter>
    <rerouter id="rr_19" edges="e19">
        <interval begin="0" end="1e9">
            <routeProbReroute id="loop_19" probability="1"/>
        </interval>
    </rerouter>
    <rerouter id="rr_20" edges="e20">
        <interval begin="0" end="1e9">
            <routeProbReroute id="loop_20" probability="1"/>
        </interval>
    </rerouter>
    <rerouter id="rr_21" edges="e21">
        <interval begin="0" end="1e9">
            <routeProbReroute id="loop_21" probability="1"/>
        </interval>
    </rerouter>
    <rerouter id="rr_22" edges="e22">
        <interval begin="0" end="1e9">
            <routeProbReroute id="loop_22" probability="1"/>
        </interval>
    </rerouter>
    <rerouter id="rr_23" edges="e23">
        <interval begin="0" end="1e9">
            <routeProbReroute id="loop_23" probability="1"/>
        </interval>
    </rerouter>
    <rerouter id="rr_24" edges="e24">
        <interval begin="0" end="1e9">
            <routeProbReroute id="loop_24" probability="1"/>
        </interval>
    </rerouter>
</additional>
