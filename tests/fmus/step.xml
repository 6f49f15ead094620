<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Step" guid="@GUID@"
  numberOfEventIndicators="0" variableNamingConvention="structured">
  <ModelExchange modelIdentifier="@ID@"/>
  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="1"/>
  <ModelVariables>
    <ScalarVariable name="x" valueReference="0" causality="local" variability="continuous" initial="calculated" description="Integral of y"><Real unit="s"/></ScalarVariable>
    <ScalarVariable name="der(x)" valueReference="1" causality="local" variability="continuous" initial="calculated"><Real derivative="1"/></ScalarVariable>
    <ScalarVariable name="T" valueReference="2" causality="parameter" variability="fixed" initial="exact" description="Time of the step"><Real unit="s" start="0.5"/></ScalarVariable>
    <ScalarVariable name="A" valueReference="3" causality="parameter" variability="fixed" initial="exact" description="Height of the step"><Real start="1"/></ScalarVariable>
    <ScalarVariable name="t_stop" valueReference="4" causality="parameter" variability="fixed" initial="exact" description="Terminate the simulation at this time (0: never)"><Real unit="s" start="0"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="5" causality="output" variability="discrete" initial="calculated" description="The step"><Real/></ScalarVariable>
    <ScalarVariable name="events" valueReference="6" causality="output" variability="discrete" initial="calculated" description="Calls of fmi2EnterEventMode"><Real/></ScalarVariable>
    <ScalarVariable name="t_poll" valueReference="7" causality="parameter" variability="fixed" initial="exact" description="Step at the first completed integrator step from this time on (0: never)"><Real unit="s" start="0"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="6" dependencies=""/>
      <Unknown index="7" dependencies=""/>
    </Outputs>
    <Derivatives>
      <Unknown index="2" dependencies=""/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="1"/><Unknown index="2"/><Unknown index="6"/><Unknown index="7"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
