<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="Ball" instantiationToken="@GUID@"
  variableNamingConvention="structured">
  <ModelExchange modelIdentifier="@ID@" needsCompletedIntegratorStep="true"/>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="3"/>
  <ModelVariables>
    <Float64 name="h" valueReference="0" causality="local" variability="continuous" initial="calculated" description="Height" unit="m"/>
    <Float64 name="v" valueReference="1" causality="local" variability="continuous" initial="calculated" description="Velocity" unit="m/s"/>
    <Float64 name="der(h)" valueReference="2" causality="local" variability="continuous" initial="calculated" unit="m/s" derivative="0"/>
    <Float64 name="der(v)" valueReference="3" causality="local" variability="continuous" initial="calculated" unit="m/s2" derivative="1"/>
    <Float64 name="g" valueReference="4" causality="parameter" variability="tunable" initial="exact" description="Gravity" unit="m/s2" start="9.81"/>
    <Float64 name="e" valueReference="5" causality="parameter" variability="tunable" initial="exact" description="Coefficient of restitution" start="0.8" min="0" max="1"/>
    <Float64 name="h0" valueReference="6" causality="parameter" variability="fixed" initial="exact" description="Initial height" unit="m" start="1"/>
    <Float64 name="height" valueReference="7" causality="output" variability="continuous" initial="calculated" description="Height above the floor" unit="m"/>
    <Float64 name="events" valueReference="8" causality="output" variability="discrete" initial="calculated" description="Calls of fmi3EnterEventMode"/>
    <Float64 name="z" valueReference="9" causality="local" variability="continuous" initial="calculated" description="Event indicator"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="7" dependencies="0"/>
    <Output valueReference="8" dependencies=""/>
    <ContinuousStateDerivative valueReference="2" dependencies="1"/>
    <ContinuousStateDerivative valueReference="3" dependencies=""/>
    <InitialUnknown valueReference="0"/>
    <InitialUnknown valueReference="1"/>
    <InitialUnknown valueReference="2"/>
    <InitialUnknown valueReference="3"/>
    <InitialUnknown valueReference="7"/>
    <InitialUnknown valueReference="8"/>
    <EventIndicator valueReference="9" dependencies="0"/>
  </ModelStructure>
</fmiModelDescription>
