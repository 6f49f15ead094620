<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="Step" instantiationToken="@GUID@"
  variableNamingConvention="structured">
  <ModelExchange modelIdentifier="@ID@" needsCompletedIntegratorStep="true"/>
  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="1"/>
  <ModelVariables>
    <Float64 name="x" valueReference="0" causality="local" variability="continuous" initial="calculated" description="Integral of y" unit="s"/>
    <Float64 name="der(x)" valueReference="1" causality="local" variability="continuous" initial="calculated" derivative="0"/>
    <Float64 name="T" valueReference="2" causality="parameter" variability="fixed" initial="exact" description="Time of the step" unit="s" start="0.5"/>
    <Float64 name="A" valueReference="3" causality="parameter" variability="fixed" initial="exact" description="Height of the step" start="1"/>
    <Float64 name="t_stop" valueReference="4" causality="parameter" variability="fixed" initial="exact" description="Terminate the simulation at this time (0: never)" unit="s" start="0"/>
    <Float64 name="y" valueReference="5" causality="output" variability="discrete" initial="calculated" description="The step"/>
    <Float64 name="events" valueReference="6" causality="output" variability="discrete" initial="calculated" description="Calls of fmi3EnterEventMode"/>
    <Float64 name="t_poll" valueReference="7" causality="parameter" variability="fixed" initial="exact" description="Step at the first completed integrator step from this time on (0: never)" unit="s" start="0"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="5" dependencies=""/>
    <Output valueReference="6" dependencies=""/>
    <ContinuousStateDerivative valueReference="1" dependencies=""/>
    <InitialUnknown valueReference="0"/>
    <InitialUnknown valueReference="1"/>
    <InitialUnknown valueReference="5"/>
    <InitialUnknown valueReference="6"/>
  </ModelStructure>
</fmiModelDescription>
